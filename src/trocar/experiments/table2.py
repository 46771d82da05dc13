"""``table2``: planning time (mean, std) and success per phase, as the paper's Table II.

N seeded dry runs of a scenario (every phase of the physics task planned as the physics run
plans it, nothing simulated: :func:`trocar.task.dry_run.dry_run`) with the free-space planner
RRTConnect, and N more with RRT* (as the thesis compared). The free-space moves (pick,
transport, place, home) are planned by the free-space planner; the port phases (approach ..
retraction) by our pivot planner, the same in both sets. Time statistics are over the runs in
which the phase was planned (not skipped); success is the fraction of all runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from trocar.experiments.spec import RunSpec, StudySpec
from trocar.experiments.stats import Row, spread
from trocar.planning.pivot_task import TASK_PHASES

#: The free-space planners compared.
PLANNERS = ("rrtconnect", "rrtstar")
#: Phase rows of a dry run, in order: a phase that occurs a second time gets ``_2``.
PHASES = tuple(
    name if name not in TASK_PHASES[:k] else f"{name}_2" for k, name in enumerate(TASK_PHASES)
)
#: Who plans each phase.
FREE_SPACE = frozenset({"home", "pick", "transport", "place", "home_2"})
#: The paper's Table II (RRTConnect, 10 runs): our phase -> (its row, time mean, std [s], success).
PAPER_TABLE_II = {
    "home": ("elbow-up start pose", 0.1742, 0.0490, 1.0),
    "transport": ("elbow-up preparation path", 0.1170, 0.0842, 1.0),
    "approach": ("approach fulcrum 2", 0.1164, 0.0880, 1.0),
    "insertion": ("insertion", 0.2495, 0.0789, 1.0),
    "pivot": ("line segment pivot", 1.8090, 2.4214, 1.0),
    "pivot_reverse": ("reverse line segment", 5.3566, 0.0868, 0.7),
}


def define(*, runs: int = 10, seed: int = 0, scenario: str = "rp3b") -> StudySpec:
    """``runs`` seeded dry runs of ``scenario`` per free-space planner."""
    specs = tuple(
        RunSpec(
            run_id=f"{planner}-seed-{s:04d}",
            job="dry_run",
            scenario=scenario,
            seed=s,
            options={"planner": planner},
        )
        for planner in PLANNERS
        for s in range(seed, seed + runs)
    )
    options = {"runs": runs, "seed": seed, "scenario": scenario}
    return StudySpec(name="table2", runs=specs, options=options)


def summarise(rows: Sequence[Row]) -> dict[str, Any]:
    """Per planner and phase: time mean/std/n over planned runs, success fraction of all runs."""
    out: dict[str, Any] = {"paper": {k: list(v) for k, v in PAPER_TABLE_II.items()}}
    for planner in PLANNERS:
        mine = [row for row in rows if row.get("option.planner") == planner]
        phases: dict[str, Any] = {}
        for phase in PHASES:
            status = [row.get(f"plan.{phase}.status") for row in mine]
            planned = [
                row.get(f"plan.{phase}.planning_time_s")
                for row in mine
                if row.get(f"plan.{phase}.status") in ("success", "failed")
            ]
            phases[phase] = {
                "planner": planner if phase in FREE_SPACE else "pivot",
                "time_s": spread(planned),
                "success": sum(s == "success" for s in status) / len(mine) if mine else None,
                "runs": len(mine),
            }
        out[planner] = phases
    return out


def _s(value: Any) -> str:
    return "-" if value is None else f"{value:.4f}"


def tables(summary: dict[str, Any]) -> list[tuple[str, list[str], list[list[Any]]]]:
    """One table: each phase's time and success with RRTConnect and RRT*, beside the paper."""
    body = []
    for phase in PHASES:
        a, b = summary["rrtconnect"][phase], summary["rrtstar"][phase]
        paper = PAPER_TABLE_II.get(phase)
        body.append(
            [
                phase,
                "free-space" if phase in FREE_SPACE else "pivot",
                f"{_s(a['time_s']['mean'])} ± {_s(a['time_s']['std'])}",
                _s(a["success"]),
                f"{_s(b['time_s']['mean'])} ± {_s(b['time_s']['std'])}",
                _s(b["success"]),
                "-" if paper is None else paper[0],
                "-" if paper is None else f"{paper[1]:.4f} ± {paper[2]:.4f}",
                "-" if paper is None else f"{paper[3]:.1f}",
            ]
        )
    headers = [
        "phase",
        "planned by",
        "time [s] (RRTConnect)",
        "success",
        "time [s] (RRT*)",
        "success",
        "paper row",
        "paper time [s]",
        "paper success",
    ]
    return [("Table II: planning time (mean ± std) and success per phase", headers, body)]


def figures(rows: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Planning time per phase and planner (one PNG, log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 3.5))
    x = np.arange(len(PHASES))
    for k, planner in enumerate(PLANNERS):
        means = [summary[planner][p]["time_s"]["mean"] or np.nan for p in PHASES]
        stds = [summary[planner][p]["time_s"]["std"] or 0.0 for p in PHASES]
        ax.bar(x + (k - 0.5) * 0.4, means, 0.4, yerr=stds, label=planner)
    ax.set_xticks(x, PHASES, rotation=45, ha="right")
    ax.set(ylabel="planning time [s]", yscale="log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "table2_times.png", dpi=120)
    plt.close(fig)
    return [("table2_times.png", "Planning time per phase (mean ± std over the runs)")]


__all__ = ["PAPER_TABLE_II", "PHASES", "define", "figures", "summarise", "tables"]
