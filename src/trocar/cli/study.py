"""``trocar study``, ``trocar export`` and ``trocar bench study``, registered on the app.

:func:`register_study_commands` adds them to the ``trocar`` app and its ``bench`` group. The
simulator is imported inside each command, so that ``trocar --help`` stays fast.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, NoReturn, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from trocar.cli.output import echo_json

T = TypeVar("T")
EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 1, 2, 130


def _fail(code: int, line: str) -> NoReturn:
    Console(stderr=True).print(Text(line, style="red"), soft_wrap=True, highlight=False)
    raise typer.Exit(code)


def _guard(call: Callable[[], T]) -> T:
    """``call``, with bad input (``TrocarError``, ``OSError``) as exit 2 and Ctrl-C as 130."""
    from trocar.errors import TrocarError

    try:
        return call()
    except KeyboardInterrupt:
        _fail(EXIT_INTERRUPTED, "interrupted; the study directory keeps the finished runs")
    except TrocarError as error:
        _fail(EXIT_BAD_INPUT, f"error: {error}")
    except OSError as error:
        _fail(EXIT_BAD_INPUT, f"error: {error.strerror or error}: {error.filename or ''}")


def _define(
    name: str,
    sweep: str | None,
    *,
    runs: int | None,
    seed: int,
    scenario: str,
    mode: str,
    box: str | None,
    base_x: str | None = None,
    base_y: str | None = None,
) -> Any:
    from trocar.experiments import ports, table1, table2
    from trocar.experiments import sweep as sweeps
    from trocar.experiments.spec import STUDIES, StudyError, parse_sweep

    if name not in STUDIES:
        raise StudyError(f"study must be one of {', '.join(STUDIES)}, got {name!r}")
    if (name == "sweep") != (sweep is not None):
        raise StudyError(
            "KEY=V1,V2,... is given to `trocar study sweep` only (for example "
            "`trocar study sweep wall.stiffness=100,500,2000`)"
        )
    if name != "ports" and (base_x is not None or base_y is not None or box is not None):
        raise StudyError("--base-x, --base-y and --box are options of `trocar study ports` only")
    if mode not in ("physics", "kinematic"):
        raise StudyError(f"--mode must be physics or kinematic, got {mode!r}")
    if name == "table1":
        return table1.define(runs=runs or 10, seed=seed, scenario=scenario, mode=mode)
    if name == "table2":
        return table2.define(runs=runs or 10, seed=seed, scenario=scenario)
    if name == "ports":
        corners = None
        if box is not None:
            corners = _floats("--box", box)
            if len(corners) != 6:
                raise StudyError(f"--box needs x0,y0,z0,x1,y1,z1 in metres, got {box!r}")
        bases = None
        if base_x is not None or base_y is not None:
            home = [float(v) for v in _scene_base()[:2]]
            xs = _floats("--base-x", base_x) if base_x is not None else home[:1]
            ys = _floats("--base-y", base_y) if base_y is not None else home[1:]
            bases = ports.base_grid(xs, ys)
        return ports.define(scenario=scenario, box=corners, bases=bases)
    assert sweep is not None
    key, values = parse_sweep(sweep)
    return sweeps.define(
        key=key, values=values, runs=runs or 1, seed=seed, scenario=scenario, mode=mode
    )


def _scene_base() -> Any:
    """The scene's robot base position [m] in W."""
    from trocar.robots import scene

    return scene.X_WB[:3, 3]


def _floats(option: str, text: str) -> list[float]:
    """A comma-separated list of numbers given to ``option``."""
    from trocar.experiments.spec import StudyError

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) for v in values):
        raise StudyError(f"{option} needs comma-separated positions in metres, got {text!r}")
    return values


def _print_tables(name: str, results: Mapping[str, Any]) -> None:
    from trocar.experiments.studies import MODULES

    console = Console()
    if not console.is_terminal:
        console = Console(width=180)  # a file or a pipe: keep each row on one line
    for title, headers, body in MODULES[name].tables(dict(results)):
        table = Table(title=escape(title))
        for header in headers:
            table.add_column(escape(str(header)))
        for row in body:
            table.add_row(*(escape(str(c)) for c in row))
        console.print(table)


def study(
    name: Annotated[str, typer.Argument(help="table1, table2, ports or sweep.")],
    sweep: Annotated[
        str | None, typer.Argument(help="For sweep: KEY=V1,V2,... (e.g. wall.stiffness=100,500).")
    ] = None,
    runs: Annotated[
        int | None,
        typer.Option(min=1, help="Runs (table1, table2: default 10); seeds per value (sweep: 1)."),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="First seed.")] = 0,
    scheduler: Annotated[
        str | None, typer.Option(help="Address of an existing Dask scheduler (tcp://host:8786).")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(min=1, help="Workers of the local cluster (default: cores).")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="Study directory; an existing one of the same study resumes."),
    ] = None,
    scenario: Annotated[str, typer.Option(help="Scenario name or TOML file.")] = "rp3b",
    mode: Annotated[str, typer.Option(help="physics or kinematic (table1, sweep).")] = "physics",
    box: Annotated[
        str | None, typer.Option(help="ports: target box x0,y0,z0,x1,y1,z1 [m] in W.")
    ] = None,
    base_x: Annotated[
        str | None,
        typer.Option(help="ports: robot base x positions X1,X2,... [m] in W (a grid with y)."),
    ] = None,
    base_y: Annotated[
        str | None,
        typer.Option(help="ports: robot base y positions Y1,Y2,... [m] in W (a grid with x)."),
    ] = None,
    dashboard: Annotated[
        str | None, typer.Option(help="Dashboard of the local cluster (e.g. 127.0.0.1:8787).")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
) -> None:
    """Run a study on Dask (a local cluster, or `--scheduler`) into a resumable study directory.

    `table1`: the paper's Table I (RCM error pivoting and still) over N physics runs of rp3b,
    beside the paper and the paper's own metric recomputed from our logs. `table2`: planning
    time and success per phase (RRTConnect and RRT* free-space moves, our pivot planner) beside
    the paper's Table II. `ports`: reachable fraction and dexterity from 120 candidate ports on
    the phantom, for the scene's robot base or each base of the grid --base-x by --base-y.
    `sweep KEY=V1,V2,...`: any scenario key over values. Writes study.toml, runs/,
    results.parquet, summary.json and report.html; exit 1 when a run did not succeed.
    """
    from trocar.experiments.execute import run_study
    from trocar.experiments.studies import finish_study
    from trocar.task.rundir import utc_stamp

    spec = _guard(
        lambda: _define(
            name,
            sweep,
            runs=runs,
            seed=seed,
            scenario=scenario,
            mode=mode,
            box=box,
            base_x=base_x,
            base_y=base_y,
        )
    )
    directory = out if out is not None else Path("studies") / f"{utc_stamp()}-{name}"
    progress = Progress(
        TextColumn(f"study {name}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs finished, {task.fields[failed]} not successful"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        disable=quiet,
    )
    bar = progress.add_task("runs", total=len(spec.runs), failed=0)
    failed = 0

    def one(row: Mapping[str, Any], done: int, total: int) -> None:
        nonlocal failed
        failed += row.get("status") != "success"
        progress.update(bar, completed=done, failed=failed)

    def resume(rows: tuple[Mapping[str, Any], ...], total: int) -> None:
        nonlocal failed
        failed = sum(row.get("status") != "success" for row in rows)
        progress.update(bar, completed=len(rows), failed=failed)

    start = time.perf_counter()
    with progress:
        run = _guard(
            lambda: run_study(
                spec,
                directory,
                scheduler=scheduler,
                workers=workers,
                on_row=one,
                dashboard=dashboard,
                on_start=resume,
            )
        )
        progress.update(bar, completed=len(run.rows))
    summary = finish_study(spec, run, wall_s=time.perf_counter() - start)
    _print_tables(name, summary["results"])
    Console().print(
        escape(
            f"{summary['finished']} of {summary['runs']} runs ({summary['resumed']} resumed), "
            f"{summary['runs_failed']} not successful, workers {len(summary['workers'])}, "
            f"{summary['wall_s']:.1f} s; study directory {run.directory.root}"
        ),
        soft_wrap=True,
        highlight=False,
    )
    if summary["runs_failed"]:
        raise typer.Exit(EXIT_FAILED)


def export(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `trocar run`.")],
    csv: Annotated[bool, typer.Option("--csv", help="Write the time series as CSV.")] = False,
    out: Annotated[
        Path | None, typer.Option(help="Output file (default RUN_DIR/timeseries.csv; .gz gzips).")
    ] = None,
) -> None:
    """Export a run's time series (timeseries.parquet) in another format."""
    from trocar.results.series import read_timeseries
    from trocar.results.series_csv import write_csv

    if not csv:
        _fail(EXIT_BAD_INPUT, "error: choose a format: --csv")
    if not run_dir.is_dir():
        _fail(EXIT_BAD_INPUT, f"error: run directory {str(run_dir)!r} does not exist")
    ts, notes = read_timeseries(run_dir)
    if ts is None:
        _fail(EXIT_BAD_INPUT, f"error: {' '.join(notes)}")
    path = _guard(lambda: write_csv(ts, out if out is not None else run_dir / "timeseries.csv"))
    for note in notes:
        Console(stderr=True).print(escape(note), soft_wrap=True)
    typer.echo(str(path))


def bench_study(
    runs: Annotated[int, typer.Option(min=1, help="Physics runs of table1.")] = 8,
    seed: Annotated[int, typer.Option(help="First seed.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    out: Annotated[
        Path | None,
        typer.Option(help="Keep the study and run directories here (default: removed)."),
    ] = None,
) -> None:
    """Study scaling: table1 on 1 and 2 local workers, and one physics run's real-time factor."""
    from trocar.bench.study import run_study_benchmark

    if out is not None and out.exists() and (not out.is_dir() or any(out.iterdir())):
        _fail(EXIT_BAD_INPUT, f"error: --out {str(out)!r} exists and is not empty")
    result = _guard(lambda: run_study_benchmark(runs=runs, seed=seed, workdir=out))
    if as_json:
        echo_json(result)
        return
    table = Table(title=f"trocar bench study ({runs} runs)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        if not isinstance(value, dict):
            table.add_row(
                escape(key), escape(f"{value:.4g}" if isinstance(value, float) else str(value))
            )
    Console().print(table)


def register_study_commands(app: typer.Typer, bench_app: typer.Typer) -> None:
    """Add ``study`` and ``export`` to ``app`` and ``study`` to its ``bench`` group."""
    app.command("study")(study)
    app.command("export")(export)
    bench_app.command("study")(bench_study)


__all__ = ["register_study_commands"]
