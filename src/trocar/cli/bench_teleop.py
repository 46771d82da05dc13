"""``trocar bench teleop``: the teleoperation's command-to-motion latency (JSON or a table)."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from trocar.cli import teleop_options as shaping
from trocar.cli.output import echo_json
from trocar.cli.progress import stage


def bench_teleop(
    scenario: Annotated[
        str, typer.Argument(help="Scenario TOML file, or the name of a shipped scenario.")
    ] = "rp3b",
    trials: Annotated[int, typer.Option(min=1, max=60, help="Button presses of each kind.")] = 6,
    live: Annotated[
        bool,
        typer.Option(
            "--live/--no-live",
            help="Also press the buttons of a served teleop page (wall time) after the API's.",
        ),
    ] = True,
    tremor_hz: shaping.TremorHz = shaping.TREMOR_HZ,
    max_acceleration: shaping.MaxAcceleration = shaping.MAX_ACCELERATION,
    max_jerk: shaping.MaxJerk = shaping.MAX_JERK,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Teleoperation latency: from a tip command to the simulated tip moving (ground truth).

    Starts a teleop session (the automatic pick and insertion in physics, about a minute), then
    presses "move 1 mm" through the Python API (simulated time from the command to the tip past
    10 % of the step; also the tip reference and the motion's 10 um onset) and, with --live,
    the buttons of a served teleop page from a second thread (wall time; ``shown``: until the
    redraw after it). latency_ms_median and latency_ms_p95 are the live page's.
    """
    from trocar.scenario import load_scenario, resolve_scenario
    from trocar.teleop import TeleopOptions
    from trocar.teleop.latency import measure_latency

    console = None if quiet else Console(stderr=True)
    spec = load_scenario(resolve_scenario(scenario))
    with stage(console, f"bench teleop: session start and {trials} presses of {spec.name}"):
        result = measure_latency(
            spec,
            trials=trials,
            live=live,
            options=TeleopOptions(
                tremor_hz=tremor_hz, max_acceleration=max_acceleration, max_jerk=max_jerk
            ),
        )
    if as_json:
        echo_json(result)
        return
    _print(result)


def _print(result: dict[str, Any]) -> None:
    table = Table(title=f"trocar bench teleop ({result['scenario']})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        if isinstance(value, list):
            continue
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)


__all__ = ["bench_teleop"]
