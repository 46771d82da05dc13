"""The ``trocar`` command-line tool.

Commands are grouped by what they do; ``trocar --help`` and ``trocar COMMAND --help`` explain
each one.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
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
    rich_markup_mode="markdown",
)
bench_app = typer.Typer(
    help="Benchmarks: measure speed and accuracy, print a table or one JSON object.",
    no_args_is_help=True,
    rich_markup_mode="markdown",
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
    _print_table(f"trocar bench ik ({poses} poses, seed {seed})", result)


@bench_app.command("rcm")
def bench_rcm(
    tasks: Annotated[int, typer.Option(min=1, help="Random pivot tasks.")] = 1000,
    repeats: Annotated[int, typer.Option(min=1, help="Plans per path type for the median.")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the random tasks.")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of a table.")
    ] = False,
) -> None:
    """Pivot planner: planning time per path type and success on random pivot tasks.

    Random tasks draw a port, a path type and a path 0.03-0.15 m deep within a 40 deg cone.
    Reachability is decided without the planner, from the closed-form feasible arm-angle
    intervals; the success rate is the planner's success among reachable tasks, and the RCM
    error is the dense check of the interpolated trajectory.
    """
    from trocar.bench.rcm import run_rcm_benchmark

    result = run_rcm_benchmark(tasks=tasks, repeats=repeats, seed=seed)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    _print_table(f"trocar bench rcm ({tasks} tasks, seed {seed})", result)
    types = Table(title="planning time per path type (median)")
    for column in ("path type", "success", "plan [ms]", "length [m]", "max RCM error [m]"):
        types.add_column(column)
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
) -> None:
    """Physics: seeded rp3b runs with the RCM loop on, and the same seeds with it off.

    Each seed offsets the position the grasp is planned from by a few mm, so the runs differ.
    Reports the grasp success rate, RCM error while pivoting and still (pooled over the runs),
    slip, wall force, MuJoCo warnings, the real-time factor and the controller's tick time,
    against the paper's Table I and the issue's goals. About 30-40 s per run and process.
    """
    from trocar.bench.sim import run_sim_benchmark

    result = run_sim_benchmark(runs=runs, processes=processes, seed=seed)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    _print_table(f"trocar bench sim ({runs} runs, seeds from {seed})", result)
    per_run = Table(title="per run")
    for column in ("seed", "RCM loop", "status", "pivot RCM mean [m]", "pivot RCM max [m]"):
        per_run.add_column(column)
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
) -> None:
    """Free-space planner in the OR scene: RRTConnect and RRT* on random queries, task moves.

    Random valid start/goal pairs (half with the instrument in the hand) are planned with OMPL,
    shortcut, timed under the joint limits and re-checked so that no arm point moves more than
    1 mm between checks; RRT* plans the blocked ones under the same budget. Also plans the
    rp3b task's free-space moves. Reports success, planning time, path length over the straight
    line, the smallest clearance and collisions found on re-check (must be 0).
    """
    from trocar.bench.plan import run_plan_benchmark

    result = run_plan_benchmark(
        queries=queries,
        rrtstar_queries=rrtstar_queries,
        budget_s=budget_s,
        seed=seed,
        processes=processes,
        dump=dump,
    )
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    _print_table(f"trocar bench plan ({queries} queries, seed {seed})", result)
    planners = Table(title="per planner")
    for column in ("planner", "queries", "success", "plan median [ms]", "p95 [ms]", "length ratio"):
        planners.add_column(column)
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
    for column in ("move", "success", "plan [ms]", "length [rad]", "reason"):
        moves.add_column(column)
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


def _print_table(title: str, result: dict[str, object]) -> None:
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.items():
        if isinstance(value, dict):
            continue
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        table.add_row(key, text)
    Console().print(table)


@app.command("run")
def run(
    scenario: Annotated[
        str,
        typer.Argument(help="Scenario TOML file, or the name of a shipped scenario (e.g. rp3b)."),
    ] = "rp3b",
    mode: Annotated[
        str,
        typer.Option(
            help="Simulation mode: physics (torque control, grasp and wall in MuJoCo) or "
            "kinematic (the planned trajectories played on the model)."
        ),
    ] = "physics",
    out: Annotated[
        Path | None, typer.Option(help="Run directory (new or empty). Default runs/<UTC>-<name>.")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Override the scenario's seed.")] = None,
    rcm_loop: Annotated[
        bool,
        typer.Option(
            "--rcm-loop/--no-rcm-loop",
            help="Physics: whether the adaptive RCM loop corrects the arm (off: it only logs).",
        ),
    ] = True,
) -> None:
    """Run one complete surgical task headless and write its run directory.

    Phases in physics (the default): home, pick, transport, approach, insertion, pivot, still,
    pivot_reverse, still, retraction, place, home; in kinematic mode the task from approach to
    retraction with the instrument fixed in the hand. The run directory holds scenario.toml
    (resolved), summary.json, timeseries.csv.gz (1 kHz) and report.html with its figures. Exit
    code 0 on success, 1 when a phase fails (the directory then says which and why), 2 on bad
    input, 3 when a monitor of the tick loop aborted the run.
    """
    from trocar.errors import TrocarError
    from trocar.results.report import REPORT
    from trocar.scenario import load_scenario, resolve_scenario
    from trocar.task import run_scenario
    from trocar.task.physics import PhysicsOptions

    console = Console()
    try:
        spec = load_scenario(resolve_scenario(scenario))
        if seed is not None:
            spec = replace(spec, seed=seed)
        if mode not in ("kinematic", "physics"):
            raise typer.BadParameter(f"mode {mode!r} is not available; allowed: kinematic, physics")
        if mode == "physics":
            options = PhysicsOptions(rcm_loop=rcm_loop)
            result = run_scenario(spec, mode="physics", out=out, physics_options=options)
        else:
            result = run_scenario(spec, mode="kinematic", out=out)
    except TrocarError as error:
        console.print(f"[red]error:[/red] {escape(str(error))}")
        raise typer.Exit(2) from error
    report = result.run_dir / REPORT
    _print_run(console, result.summary)
    console.print(f"run directory: {result.run_dir}")
    console.print(f"report: {report}")
    if result.status == "aborted":
        raise typer.Exit(3)
    if result.status != "success":
        raise typer.Exit(1)


def _print_run(console: Console, summary: dict[str, Any]) -> None:
    table = Table(title=f"{summary['scenario']} ({summary['mode']}): {summary['status']}")
    for column in (
        "phase",
        "status",
        "planning [ms]",
        "duration [s]",
        "RCM mean [m]",
        "RCM max [m]",
    ):
        table.add_column(column)
    from trocar.results.metrics import RCM_PHASES

    per_phase = summary.get("rcm", {}).get("per_phase", {})
    for row in summary.get("phases", []):
        # The RCM error of a phase whose tool is not in (or at) the port says nothing.
        near_port = row["name"] in (*RCM_PHASES, "approach") and row.get("samples")
        stats = per_phase.get(row["name"], {}) if near_port else {}
        mean, peak = stats.get("mean_m"), stats.get("max_m")
        table.add_row(
            row["name"],
            row["status"],
            f"{1e3 * row['planning_time_s']:.2f}",
            f"{row['duration_s']:.2f}",
            "-" if mean is None else f"{mean:.2e}",
            "-" if peak is None else f"{peak:.2e}",
        )
    console.print(table)
    failure = summary.get("failure")
    if failure:
        phase, reason = escape(str(failure["phase"])), escape(str(failure["reason"]))
        console.print(f"[red]failed in {phase}:[/red] {reason}")
    rcm = summary.get("rcm", {})
    for group in ("pivoting", "still"):
        stats = rcm.get(group, {})
        if stats.get("n"):
            console.print(
                f"RCM error {group}: mean {stats['mean_m']:.3e} m, std {stats['std_m']:.3e} m,"
                f" max {stats['max_m']:.3e} m, n = {stats['n']}"
            )
    paper = summary.get("paper", {})
    if paper:
        console.print(
            f"paper (Table I): pivoting mean {paper['pivoting_mean_m']:.2e} m,"
            f" still mean {paper['still_mean_m']:.2e} m (a one-component metric, see README)"
        )


def main() -> None:
    """Entry point of the ``trocar`` console script."""
    app()
