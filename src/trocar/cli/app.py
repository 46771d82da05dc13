"""The ``trocar`` command-line tool.

Commands are grouped by what they do; ``trocar --help`` and ``trocar COMMAND --help`` explain
each one.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, NoReturn, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from trocar import __version__
from trocar.cli import view as view_cli
from trocar.cli.bench_faults import bench_faults
from trocar.cli.bench_profile import bench_profile
from trocar.cli.bench_teleop import bench_teleop
from trocar.cli.output import echo_json
from trocar.cli.perceive import register as register_perceive
from trocar.cli.progress import RunProgress, stage
from trocar.cli.study import register_study_commands

if TYPE_CHECKING:
    from trocar.scenario import Scenario
    from trocar.task.dry_run import DryRunResult
    from trocar.task.run import RunResult

T = TypeVar("T")
#: The simulation modes of ``trocar run``.
RunMode = Literal["physics", "kinematic"]
#: How the physics pick finds the instrument (``trocar run --perception``).
Perception = Literal["vision", "ground-truth"]

#: Exit codes (DESIGN.md): success, a phase failed, bad input, a safety abort, an internal error,
#: interrupted.
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_ABORTED, EXIT_ERROR, EXIT_INTERRUPTED = (
    0,
    1,
    2,
    3,
    4,
    130,
)
#: The exit code of a run by its summary's status.
RUN_STATUS_EXIT = {
    "success": EXIT_OK,
    "failed": EXIT_FAILED,
    "aborted": EXIT_ABORTED,
    "error": EXIT_ERROR,
    "interrupted": EXIT_INTERRUPTED,
}
#: The file of a run directory that holds the traceback of an internal error: the same name as
#: ``trocar.task.run.ERROR_LOG`` (a test checks), not imported from there because the CLI shows
#: its first output before it imports the simulator.
ERROR_LOG = "error.log"

app = typer.Typer(
    name="trocar",
    help=(
        "Simulator of robot-assisted laparoscopic surgery: a KUKA LBR iiwa 14 with a Barrett"
        " BH8-282 hand pivots a laparoscopic instrument about a trocar point (RCM)."
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode="markdown",
)
bench_app = typer.Typer(
    help="Benchmarks: measure speed and accuracy, print a table or one JSON object.",
    no_args_is_help=True,
    rich_markup_mode="markdown",
)
app.add_typer(bench_app, name="bench")
register_study_commands(app, bench_app)
bench_app.command("profile")(bench_profile)
bench_app.command("teleop")(bench_teleop)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"trocar {__version__}")
        raise typer.Exit


@app.callback()
def main_callback(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Simulator of robot-assisted laparoscopic surgery (RCM pivoting with a KUKA iiwa 14)."""


@bench_app.command("ik")
def bench_ik(
    poses: Annotated[
        int, typer.Option(min=10, help="Random poses for the closed-form solver.")
    ] = 10_000,
    numeric_poses: Annotated[
        int, typer.Option(min=1, help="Poses given to the numeric baselines (slow).")
    ] = 500,
    seed: Annotated[int, typer.Option(help="Seed of the random joint configurations.")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Closed-form iiwa IK (all 8 configurations) against numeric IK baselines.

    Draws random joint configurations inside the limits, solves their flange poses with the
    closed-form solver (one pose per call, then all in one batch) and with damped least squares
    (KDL-style) and TRAC-IK (if installed) from one fixed start, and reports time per pose,
    accuracy of every returned solution and success rates.
    """
    from trocar.bench.ik import run_ik_benchmark

    text = f"bench ik: {poses} poses (closed form), {numeric_poses} numeric"
    result = _guarded(
        Console(stderr=True),
        lambda: run_ik_benchmark(poses=poses, seed=seed, numeric_poses=numeric_poses),
        stage(_progress_console(quiet), text),
    )
    if as_json:
        echo_json(result)
        return
    _print_table(f"trocar bench ik ({poses} poses, seed {seed})", result)


@bench_app.command("rcm")
def bench_rcm(
    tasks: Annotated[int, typer.Option(min=1, help="Random pivot tasks.")] = 1000,
    repeats: Annotated[int, typer.Option(min=1, help="Plans per path type for the median.")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the random tasks.")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Pivot planner: planning time per path type and success on random pivot tasks.

    Random tasks draw a port, a path type and a path 0.03-0.15 m deep within a 40 deg cone.
    Reachability is decided without the planner, from the closed-form feasible arm-angle
    intervals; the success rate is the planner's success among reachable tasks, and the RCM
    error is the dense check of the interpolated trajectory.
    """
    from trocar.bench.rcm import run_rcm_benchmark

    text = f"bench rcm: {tasks} tasks, {repeats} repeats per path type"
    result = _guarded(
        Console(stderr=True),
        lambda: run_rcm_benchmark(tasks=tasks, repeats=repeats, seed=seed),
        stage(_progress_console(quiet), text),
    )
    if as_json:
        echo_json(result)
        return
    _print_table(f"trocar bench rcm ({tasks} tasks, seed {seed})", result)
    types = Table(title="planning time per path type (median)")
    _columns(types, "path type", "success", "plan [ms]", "length [m]", "max RCM error [m]")
    for kind, row in result["per_path_type"].items():
        types.add_row(
            kind,
            str(row["success"]),
            f"{row['plan_ms_median']:.2f}",
            f"{row['length_m']:.3f}",
            f"{row['rcm_check_max_m']:.2e}",
        )
    Console().print(types)


@bench_app.command("sim")
def bench_sim(
    runs: Annotated[int, typer.Option(min=1, help="Seeded physics runs of rp3b.")] = 10,
    processes: Annotated[int, typer.Option(min=1, help="Worker processes.")] = 2,
    seed: Annotated[int, typer.Option(help="First seed (runs use seed .. seed + runs - 1).")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Physics: seeded rp3b runs with the RCM loop on, and the same seeds with it off.

    Each seed offsets the position the grasp is planned from by a few mm, so the runs differ.
    Reports the grasp success rate, RCM error while pivoting and still (pooled over the runs),
    slip, wall force, MuJoCo warnings, the real-time factor and the controller's tick time,
    against the paper's Table I and the issue's goals. About 45-55 s per run and process (2 cores).
    """
    from trocar.bench.sim import run_sim_benchmark

    text = (
        f"bench sim: {2 * runs} physics runs (RCM loop on and off) in {processes} processes,"
        " about 45-55 s per run"
    )
    console = _progress_console(quiet)
    finished: list[dict[str, Any]] = []

    def one_done(row: dict[str, Any]) -> None:
        finished.append(row)
        if console is not None:
            mean = row["pivoting"].get("mean_m")
            rcm = "-" if mean is None else f"{mean:.2e}"
            loop = "on" if row["rcm_loop"] else "off"
            console.print(
                escape(
                    f"bench sim: run {len(finished)} of {2 * runs} done (seed {row['seed']}, "
                    f"RCM loop {loop}): {row['status']}, pivoting RCM mean [m] {rcm}"
                ),
                soft_wrap=True,
                highlight=False,
            )

    result = _guarded(
        Console(stderr=True),
        lambda: run_sim_benchmark(runs=runs, processes=processes, seed=seed, on_run=one_done),
        stage(console, text),
    )
    if as_json:
        echo_json(result)
        return
    _print_table(f"trocar bench sim ({runs} runs, seeds from {seed})", result)
    per_run = Table(title="per run")
    _columns(per_run, "seed", "RCM loop", "status", "pivot RCM mean [m]", "pivot RCM max [m]")
    for row in result["per_run"]:
        pivot = row["pivoting"]
        per_run.add_row(
            str(row["seed"]),
            "on" if row["rcm_loop"] else "off",
            row["status"],
            "-" if pivot.get("mean_m") is None else f"{pivot['mean_m']:.2e}",
            "-" if pivot.get("max_m") is None else f"{pivot['max_m']:.2e}",
        )
    Console().print(per_run)


bench_app.command("faults")(bench_faults)


@bench_app.command("plan")
def bench_plan(
    queries: Annotated[int, typer.Option(min=1, help="Random queries (RRTConnect).")] = 300,
    rrtstar_queries: Annotated[
        int, typer.Option(min=0, help="Most blocked queries also planned by RRT*.")
    ] = 40,
    budget_s: Annotated[
        float, typer.Option("--budget-s", min=0.001, help="Search budget per try [s].")
    ] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the random queries.")] = 0,
    processes: Annotated[int, typer.Option(min=1, help="Worker processes.")] = 2,
    dump: Annotated[
        Path | None,
        typer.Option(help="Directory for one CSV per query (t, q1..q7) and an index CSV."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Free-space planner in the OR scene: RRTConnect and RRT* on random queries, task moves.

    Random valid start/goal pairs (half with the instrument in the hand) are planned with OMPL,
    shortcut, timed under the joint limits and re-checked so that no arm point moves more than
    1 mm between checks; RRT* plans the blocked ones under the same budget. Also plans the
    rp3b task's free-space moves. Reports success, planning time, path length over the straight
    line, the smallest clearance and collisions found on re-check (must be 0).
    """
    from trocar.bench.plan import run_plan_benchmark

    text = f"bench plan: {queries} queries in {processes} processes, budget {budget_s:g} s"
    result = _guarded(
        Console(stderr=True),
        lambda: run_plan_benchmark(
            queries=queries,
            rrtstar_queries=rrtstar_queries,
            budget_s=budget_s,
            seed=seed,
            processes=processes,
            dump=dump,
        ),
        stage(_progress_console(quiet), text),
    )
    if as_json:
        echo_json(result)
        return
    _print_table(f"trocar bench plan ({queries} queries, seed {seed})", result)
    planners = Table(title="per planner")
    _columns(
        planners, "planner", "queries", "success", "plan median [ms]", "p95 [ms]", "length ratio"
    )
    for name, row in result["per_planner"].items():
        planners.add_row(
            name,
            str(row["queries"]),
            "-" if row["success_rate"] is None else f"{row['success_rate']:.3f}",
            f"{row['plan_ms_median']:.1f}",
            f"{row['plan_ms_p95']:.1f}",
            "-" if row["path_length_ratio"] is None else f"{row['path_length_ratio']:.3f}",
        )
    Console().print(planners)
    moves = Table(title="rp3b task moves")
    _columns(moves, "move", "success", "plan [ms]", "length [rad]", "reason")
    for name, row in result["task_moves"].items():
        if "success" not in row:
            continue
        moves.add_row(
            escape(name),
            str(row["success"]),
            f"{row.get('plan_ms', 0.0):.1f}",
            f"{row.get('path_length_rad', float('nan')):.3f}",
            escape(str(row.get("reason", ""))),
        )
    Console().print(moves)


def _progress_console(quiet: bool) -> Console | None:
    """The console progress goes to: stderr, or None with ``--quiet``."""
    return None if quiet else Console(stderr=True)


def _print_table(title: str, result: dict[str, object]) -> None:
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        if isinstance(value, dict):
            continue
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        table.add_row(escape(key), escape(text))
    Console().print(table)


@app.command("run")
def run(
    scenario: Annotated[
        str,
        typer.Argument(help="Scenario TOML file, or the name of a shipped scenario (e.g. rp3b)."),
    ] = "rp3b",
    mode: Annotated[
        RunMode,
        typer.Option(
            help="Simulation mode: physics (torque control, grasp and wall in MuJoCo) or "
            "kinematic (the planned trajectories played on the model)."
        ),
    ] = "physics",
    out: Annotated[
        Path | None,
        typer.Option(
            help="Run directory (new or empty). Default: runs/UTC-STAMP-NAME (the UTC time as "
            "yyyymmdd-HHMMSS and the scenario name)."
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Override the scenario's seed.")] = None,
    rcm_loop: Annotated[
        bool,
        typer.Option(
            "--rcm-loop/--no-rcm-loop",
            help="Physics: whether the adaptive RCM loop corrects the arm (off: it only logs).",
        ),
    ] = True,
    perception: Annotated[
        Perception,
        typer.Option(
            help="Physics: how the pick finds the instrument: vision (the hand's stereo cameras, "
            "IBVS, stereo pose) or ground-truth (the simulator's pose).",
        ),
    ] = "vision",
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run",
            help="Plan every phase of the physics task and print the plan; simulate nothing, "
            "write nothing. Exit code 0 when every phase plans, 1 otherwise.",
        ),
    ] = False,
    video: Annotated[
        bool,
        typer.Option(
            "--video",
            help="Also render RUN_DIR/video.mp4 (as trocar video does), in a second process "
            "while the run goes.",
        ),
    ] = False,
    view: Annotated[
        bool,
        typer.Option("--view", help="Show the run live in the browser (prints the address)."),
    ] = False,
    port: Annotated[
        int, typer.Option(min=0, max=65535, help="--view: TCP port on 127.0.0.1.")
    ] = 8080,
) -> None:
    """Run one complete surgical task headless and write its run directory.

    Phases in physics (the default): home, pick, transport, approach, insertion, pivot, still,
    pivot_reverse, still, retraction, place, home; in kinematic mode the task from approach to
    retraction with the instrument fixed in the hand. The run directory holds scenario.toml
    (resolved), summary.json, timeseries.parquet (1 kHz) and report.html with its figures.
    Progress goes to stderr (a live display on a terminal, one line per phase otherwise).

    Exit codes: 0 success, 1 a phase failed (the run directory says which and why), 2 bad input
    (the scenario, an option, an output directory that cannot be written), 3 a monitor of the
    tick loop aborted the run, 4 an internal error (traceback in the run directory's error.log),
    130 interrupted (Ctrl-C; the run directory keeps what ran).
    """
    err = Console(stderr=True)
    if dry_run:
        if mode != "physics":
            raise typer.BadParameter("--dry-run plans the physics task", param_hint="--mode")
        _dry_run(err, scenario, seed=seed, quiet=quiet)
    progress: Any = None if quiet else RunProgress(err, title=Path(scenario).stem)
    if video:
        progress = recorder = view_cli.video_recorder(progress)
    if view:
        progress = view_cli.live_view(progress, port)
    result = _guarded(
        err,
        lambda: _run_task(
            scenario,
            mode=mode,
            out=out,
            seed=seed,
            rcm_loop=rcm_loop,
            progress=progress,
            perception=perception,
        ),
        progress,
    )
    from trocar.results.report import REPORT

    console = Console()
    _print_run(console, result.summary)
    console.print(f"run directory: {escape(str(result.run_dir))}", soft_wrap=True)
    if video:
        written = view_cli.finish_video(recorder, result.run_dir, quiet=quiet)
        console.print(f"video: {escape(str(written.path))}", soft_wrap=True)
    console.print(f"report: {escape(str(result.run_dir / REPORT))}", soft_wrap=True)
    raise typer.Exit(RUN_STATUS_EXIT.get(result.status, EXIT_ERROR))


def _dry_run(err: Console, argument: str, *, seed: int | None, quiet: bool) -> NoReturn:
    """Plan the scenario named by ``argument``, print the plan and exit (see :func:`run`)."""

    def plan() -> tuple[str, DryRunResult]:
        from trocar.task.dry_run import dry_run

        spec = _load(argument, seed)
        with stage(None if quiet else err, f"{spec.name}: planning every phase"):
            return spec.name, dry_run(spec)

    name, result = _guarded(err, plan)
    console = Console()
    status = "success" if result.success else "failed"
    table = Table(title=escape(f"{name} (dry run): {status}"))
    table.add_column("phase", no_wrap=True)
    table.add_column("status")
    for header in ("planning [ms]", "planned duration [s]"):
        table.add_column(escape(header), justify="right")
    for row in result.rows:
        planned, tried = row["status"] == "success", row["status"] != "skipped"
        table.add_row(
            escape(str(row["name"])),
            escape(str(row["status"])),
            f"{1e3 * row['planning_time_s']:.1f}" if tried else "-",
            f"{row['duration_s']:.2f}" if planned else "-",
        )
    console.print(table)
    if not result.success:
        phase, reason = escape(str(result.failure_phase)), escape(result.reason)
        console.print(f"[red]does not plan in {phase}:[/red] {reason}", soft_wrap=True)
    console.print(
        f"planned duration {result.duration_s:.2f} s, planning {result.planning_time_s:.2f} s,"
        f" wall {result.wall_time_s:.2f} s (the hand's closing is not in the durations)",
        soft_wrap=True,
    )
    raise typer.Exit(EXIT_OK if result.success else EXIT_FAILED)


def _load(argument: str, seed: int | None) -> Scenario:
    """The scenario named by ``argument`` (a file or a shipped name), with ``seed`` if given."""
    from trocar.scenario import load_scenario, resolve_scenario

    spec = load_scenario(resolve_scenario(argument))
    return spec if seed is None else replace(spec, seed=seed)


def _run_task(
    argument: str,
    *,
    mode: RunMode,
    out: Path | None,
    seed: int | None,
    rcm_loop: bool,
    progress: Any,
    perception: Perception = "vision",
) -> RunResult:
    """Load the scenario named by ``argument`` and run it (see :func:`run`)."""
    from trocar.sim import SceneModel
    from trocar.task import run_scenario
    from trocar.task.physics import PhysicsOptions
    from trocar.task.run import true_fulcrum

    spec = _load(argument, seed)
    if progress is not None:
        fulcrum = true_fulcrum(SceneModel(), spec)
        progress.prepare(
            name=spec.name, mode=mode, rows=_phase_rows(mode, spec.port.source), fulcrum=fulcrum
        )
    if mode == "physics":
        options = PhysicsOptions(rcm_loop=rcm_loop, perception=perception)
        return run_scenario(
            spec, mode="physics", out=out, physics_options=options, progress=progress
        )
    return run_scenario(spec, mode="kinematic", out=out, progress=progress)


def _phase_rows(mode: RunMode, port_source: str = "known") -> tuple[str, ...]:
    """The summary rows of a run in ``mode``, in order."""
    if mode == "physics":
        from trocar.task.physics import physics_phases

        phases = physics_phases(port_source=port_source)
        return tuple(row for phase in phases for row in phase.rows)
    from trocar.planning.pivot_task import PHASES

    return PHASES


def _guarded(
    err: Console, call: Callable[[], T], within: AbstractContextManager[object] | None = None
) -> T:
    """Run ``call`` (inside ``within``, a progress), turning what it raises into a line and a code.

    ``TrocarError`` (bad input) and ``OSError`` (a path that cannot be written): exit 2;
    ``KeyboardInterrupt``: exit 130, saying where the run directory is; any other exception:
    exit 4 with its type, message and where its traceback is (the ``run_dir`` attribute that
    :func:`~trocar.task.run.run_scenario` gives an exception of a run). With the environment
    variable ``TROCAR_TRACEBACK=1`` an internal error is raised with its traceback instead.
    """
    from trocar.errors import TrocarError, interrupt_of

    try:
        with within if within is not None else nullcontext():
            return call()
    except KeyboardInterrupt as error:
        _interrupted(err, error)
    except TrocarError as error:
        _exit(err, EXIT_BAD_INPUT, f"error: {error}")
    except OSError as error:
        name = f": {error.filename}" if error.filename else ""
        _exit(err, EXIT_BAD_INPUT, f"error: {error.strerror or error}{name}")
    except Exception as error:
        if os.environ.get("TROCAR_TRACEBACK") == "1":
            raise
        if interrupt_of(error) is not None:  # a Ctrl-C inside a compiled call
            _interrupted(err, error)
        run_dir = getattr(error, "run_dir", None)
        where = (
            f"traceback in {Path(run_dir) / ERROR_LOG}"
            if run_dir is not None
            else "TROCAR_TRACEBACK=1 shows the traceback"
        )
        _exit(err, EXIT_ERROR, f"error: {type(error).__name__}: {error} ({where})")


def _interrupted(err: Console, error: BaseException) -> NoReturn:
    """Exit 130 for a Ctrl-C, saying where the run directory is (if the run made one)."""
    run_dir = getattr(error, "run_dir", None)
    where = "" if run_dir is None else f"; the run directory keeps what ran: {run_dir}"
    _exit(err, EXIT_INTERRUPTED, f"interrupted{where}")


def _exit(err: Console, code: int, line: str) -> NoReturn:
    """Print ``line`` on ``err`` (one line: no markup, no wrapping) and exit with ``code``."""
    err.print(Text(line, style="red" if code else ""), soft_wrap=True, highlight=False)
    raise typer.Exit(code)


def _print_run(console: Console, summary: dict[str, Any]) -> None:
    from trocar.results.metrics import RCM_PHASES

    table = Table(title=escape(f"{summary['scenario']} ({summary['mode']}): {summary['status']}"))
    # Units on a second header line: the table fits 80 columns with every phase name whole.
    table.add_column("phase", no_wrap=True)
    table.add_column("status")
    for header in ("planning\n[ms]", "duration\n[s]", "RCM mean\n[m]", "RCM max\n[m]"):
        table.add_column(escape(header), justify="right")
    per_phase = summary.get("rcm", {}).get("per_phase", {})
    for row in summary.get("phases", []):
        # The RCM error of a phase whose tip is not in the port says nothing.
        near_port = row["name"] in RCM_PHASES and row.get("samples")
        stats = per_phase.get(row["name"], {}) if near_port else {}
        mean, peak = stats.get("mean_m"), stats.get("max_m")
        table.add_row(
            escape(row["name"]),
            escape(row["status"]),
            f"{1e3 * row['planning_time_s']:.2f}",
            f"{row['duration_s']:.2f}",
            "-" if mean is None else f"{mean:.2e}",
            "-" if peak is None else f"{peak:.2e}",
        )
    console.print(table)
    failure = summary.get("failure")
    if failure:
        phase, reason = escape(str(failure["phase"])), escape(str(failure["reason"]))
        console.print(f"[red]failed in {phase}:[/red] {reason}", soft_wrap=True)
    rcm = summary.get("rcm", {})
    paper = summary.get("paper", {})
    groups = [g for g in ("pivoting", "still") if rcm.get(g, {}).get("n")]
    if not groups:
        return
    caption = "paper: Table I, a one-component metric (see README)" if paper else None
    stats_table = Table(title="RCM error", caption=caption)
    _columns(stats_table, "", "mean [m]", "std [m]", "max [m]", "samples")
    if paper:
        _columns(stats_table, "paper mean [m]")
    for group in groups:
        stats = rcm[group]
        cells = [
            group,
            f"{stats['mean_m']:.3e}",
            f"{stats['std_m']:.3e}",
            f"{stats['max_m']:.3e}",
            str(stats["n"]),
        ]
        if paper:
            value = paper.get(f"{group}_mean_m")
            cells.append("-" if value is None else f"{value:.2e}")
        stats_table.add_row(*cells)
    console.print(stats_table)


def _columns(table: Table, *headers: str) -> None:
    """Add columns whose headers are plain text (units such as ``[ms]`` are not rich markup)."""
    for header in headers:
        table.add_column(escape(header))


app.command("video")(view_cli.video)
app.command("view")(view_cli.view)
app.command("teleop")(view_cli.teleop)
register_perceive(app, bench_app, sys.modules[__name__])


def main() -> None:
    """Entry point of the ``trocar`` console script."""
    app()
