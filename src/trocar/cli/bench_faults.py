"""``trocar bench faults``: the safety monitor under injected faults (trocar.bench.faults)."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from trocar.cli.output import echo_json


def bench_faults(
    seeds: Annotated[int, typer.Option(min=1, help="Seeds per fault type and size.")] = 5,
    sizes: Annotated[
        str, typer.Option(help="Comma-separated sizes: small, large.")
    ] = "small,large",
    types: Annotated[
        str,
        typer.Option(
            help="Comma-separated fault types (default all): tracker, tracker_dropout, "
            "fulcrum_shift, breathing, impulse, torque_noise."
        ),
    ] = "",
    shipped: Annotated[
        bool,
        typer.Option(
            "--shipped/--no-shipped", help="Also run the 8 shipped scenarios without faults."
        ),
    ] = True,
    headline: Annotated[
        bool,
        typer.Option(
            "--headline/--no-headline",
            help="Also run the breathing (with and without tracking) and tracker headline runs.",
        ),
    ] = True,
    processes: Annotated[int, typer.Option(min=1, help="Worker processes.")] = 2,
    seed: Annotated[int, typer.Option(help="First seed.")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
) -> None:
    """Physics: each fault type at two sizes x seeds on rp3b, the safety monitor on.

    Counts the runs that survived, aborted safely (the retraction brought the tip out with the
    wall force within its limit), were unsafe or had a NaN; the false trips of the shipped
    scenarios without faults; the RCM error with 5 mm / 0.25 Hz breathing (with and without
    fulcrum tracking) and with a 0.25 mm / 60 Hz / 20 ms tracker. About 2 minutes per physics
    run and process on 2 cores: the full benchmark is 71 runs.
    """
    from trocar.bench.faults import CASES, run_faults_benchmark

    chosen = tuple(t for t in types.split(",") if t) or tuple(CASES)
    bad = [t for t in chosen if t not in CASES]
    if bad:
        raise typer.BadParameter(
            f"unknown {bad}; allowed: {', '.join(CASES)}", param_hint="--types"
        )
    size_list = tuple(s for s in sizes.split(",") if s)
    if not size_list or any(s not in ("small", "large") for s in size_list):
        raise typer.BadParameter("allowed: small, large", param_hint="--sizes")
    err = Console(stderr=True)

    def one(row: Any) -> None:
        if not quiet:
            err.print(
                escape(
                    f"bench faults: {row['type']} {row['size']} seed {row['seed']}: "
                    f"{row['status']} ({row['outcome']})"
                ),
                soft_wrap=True,
                highlight=False,
            )

    result = run_faults_benchmark(
        types=chosen,
        sizes=size_list,
        seeds=seeds,
        seed=seed,
        processes=processes,
        shipped=shipped,
        headline=headline,
        on_run=one,
    )
    if as_json:
        echo_json(result)
        return
    table = Table(title=f"trocar bench faults ({seeds} seeds)")
    for column in ("type", "runs", "survived", "aborted safely", "unsafe", "NaN", "max e_rcm [m]"):
        table.add_column(column)
    for name, row in result["types"].items():
        e = row["max_rcm_error_m"]
        table.add_row(
            name,
            str(row["runs"]),
            str(row["survived"]),
            str(row["aborted_safely"]),
            str(row["unsafe"]),
            str(row["nan_runs"]),
            "-" if e is None else f"{e:.2e}",
        )
    Console().print(table)
    for key in (
        "false_trips",
        "breathing_rcm_mean_m",
        "breathing_rcm_mean_m_no_tracking",
        "tracker_rcm_mean_m",
        "unsafe_total",
        "nan_runs_total",
    ):
        Console().print(f"{key}: {result[key]}")


__all__ = ["bench_faults"]
