"""The ``trocar`` command-line tool.

Commands are grouped by what they do; ``trocar --help`` and ``trocar COMMAND --help`` explain
each one.
"""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from trocar import __version__

app = typer.Typer(
    name="trocar",
    help=(
        "Simulator of robot-assisted laparoscopic surgery: a KUKA LBR iiwa 14 with a Barrett"
        " BH8-282 hand pivots a laparoscopic instrument about a trocar point (RCM)."
    ),
    no_args_is_help=True,
    add_completion=False,
)
bench_app = typer.Typer(
    help="Benchmarks: measure speed and accuracy, print a table or one JSON object.",
    no_args_is_help=True,
)
app.add_typer(bench_app, name="bench")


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
) -> None:
    """Closed-form iiwa IK (all 8 configurations) against numeric IK baselines.

    Draws random joint configurations inside the limits, solves their flange poses with the
    closed-form solver (one pose per call, then all in one batch) and with damped least squares
    (KDL-style) and TRAC-IK (if installed) from one fixed start, and reports time per pose,
    accuracy of every returned solution and success rates.
    """
    from trocar.bench.ik import run_ik_benchmark

    result = run_ik_benchmark(poses=poses, seed=seed, numeric_poses=numeric_poses)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    table = Table(title=f"trocar bench ik ({poses} poses, seed {seed})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        if isinstance(value, dict):
            continue
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        table.add_row(key, text)
    Console().print(table)


def main() -> None:
    """Entry point of the ``trocar`` console script."""
    app()
