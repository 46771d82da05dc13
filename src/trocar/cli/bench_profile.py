"""``trocar bench profile``: where the CPU time of a physics run goes, per tick and part."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from trocar.cli.output import echo_json
from trocar.cli.progress import stage

#: How the physics pick finds the instrument.
Perception = Literal["vision", "ground-truth"]


def bench_profile(
    scenario: Annotated[
        str, typer.Argument(help="Scenario TOML file, or the name of a shipped scenario.")
    ] = "rp3b",
    cprofile: Annotated[
        int,
        typer.Option(min=0, help="Also run under cProfile and list this many functions."),
    ] = 0,
    perception: Annotated[
        Perception,
        typer.Option(help="How the pick finds the instrument (as trocar run --perception)."),
    ] = "vision",
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Physics speed: real-time factor on one core and CPU time per tick of each part.

    Runs the scenario's physics task twice in this process (plain, then with a CPU-time timer
    around each part: MuJoCo's step, the wall model, sensing, the controller, its dynamics
    model, the RCM loop, the finger control, the tick loop's own logging) and writes its run
    directory once into a temporary folder. Times are CPU time (``time.process_time``), which
    other processes on the machine do not inflate as much as wall time.
    """
    from trocar.bench.tick_profile import run_profile

    console = None if quiet else Console(stderr=True)
    runs = "three" if cprofile else "two"
    with stage(console, f"bench profile: {runs} physics runs of {scenario}"):
        result = run_profile(scenario, cprofile=cprofile, perception=perception)
    if as_json:
        echo_json(result)
        return
    _print(result)


def _print(result: dict[str, Any]) -> None:
    out = Console()
    head = Table(title=f"trocar bench profile ({escape(str(result['scenario']))})")
    head.add_column("metric")
    head.add_column("value", justify="right")
    for key in (
        "real_time_factor",
        "real_time_factor_wall",
        "cpu_us_per_tick",
        "ticks",
        "physics_cpu_s",
        "physics_wall_s",
        "write_cpu_s",
        "pivot_rcm_mean_m",
        "mujoco_warnings",
        "timed_run_identical",
    ):
        value = result.get(key)
        head.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    out.print(head)
    parts = Table(title="CPU time per tick [us] (exclusive)")
    parts.add_column("part")
    parts.add_column("us/tick", justify="right")
    parts.add_column("calls", justify="right")
    calls = result["parts_calls"]
    for name, value in result["parts_us_per_tick"].items():
        parts.add_row(name, f"{value:.1f}", str(calls.get(name, "-")))
    out.print(parts)
    if "cprofile_top" in result:
        top = Table(title="cProfile: most own CPU time")
        for column in ("function", "calls", "own [s]", "cumulative [s]"):
            top.add_column(escape(column))
        for row in result["cprofile_top"]:
            top.add_row(
                escape(row["function"]),
                str(row["calls"]),
                f"{row['own_s']:.3f}",
                f"{row['cumulative_s']:.3f}",
            )
        out.print(top)


__all__ = ["bench_profile"]
