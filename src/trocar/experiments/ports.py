"""``ports``: port placement over candidate ports on the phantom surface.

One run per candidate port (:func:`~trocar.experiments.reach.candidate_ports`, 120 by default)
and one per named port F1..F4 for comparison; each gives the fraction of the target points
(the scenario's tip path in its port's frame, or a box) reached under the RCM with the elbow
up, and the minimum and mean dexterity (:mod:`trocar.experiments.reach`). The best port has the
largest reachable fraction, then the largest minimum dexterity, then the largest mean.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trocar.experiments.reach import candidate_ports
from trocar.experiments.spec import RunSpec, StudySpec
from trocar.experiments.stats import Row
from trocar.robots import scene


def define(
    *,
    scenario: str = "rp3b",
    n_x: int = 10,
    n_arc: int = 12,
    box: Sequence[float] | None = None,
) -> StudySpec:
    """``n_x * n_arc`` candidate ports and the four named ones, targets the path or ``box``."""
    extra = {} if box is None else {"box": [float(b) for b in box]}
    named = [
        (name, [*map(float, p), float(a)])
        for name, p, a in zip(
            scene.PORT_NAMES, scene.PORT_POSITIONS, scene.PORT_ANGLES, strict=True
        )
    ]
    candidates = [
        (f"port-{k:03d}", [float(v) for v in c]) for k, c in enumerate(candidate_ports(n_x, n_arc))
    ]
    specs = tuple(
        RunSpec(run_id=rid, job="port", scenario=scenario, seed=0, options={"port": port, **extra})
        for rid, port in [*candidates, *named]
    )
    options: dict[str, Any] = {"scenario": scenario, "n_x": n_x, "n_arc": n_arc, **extra}
    return StudySpec(name="ports", runs=specs, options=options)


def _key(row: Row) -> tuple[float, float, float]:
    return (
        float(row.get("reachable_fraction") or 0.0),
        float(row.get("dexterity_min") or 0.0),
        float(row.get("dexterity_mean") or 0.0),
    )


def summarise(rows: Sequence[Row]) -> dict[str, Any]:
    """The best candidate, the named ports' results and how many candidates reach everything."""
    ok = [row for row in rows if row.get("status") == "success"]
    candidates = [row for row in ok if str(row["run_id"]).startswith("port-")]
    fields = ("reachable_fraction", "dexterity_min", "dexterity_mean", "n_reached", "n_targets")

    def brief(row: Row) -> dict[str, Any]:
        port = [row.get(f"port_{c}") for c in ("x", "y", "z", "rotation_x")]
        return {"run_id": row["run_id"], "port": port, **{f: row.get(f) for f in fields}}

    best = max(candidates, key=_key) if candidates else None
    return {
        "candidates": len(candidates),
        "full_reach": sum(row.get("reachable_fraction") == 1.0 for row in candidates),
        "any_reach": sum((row.get("reachable_fraction") or 0) > 0 for row in candidates),
        "best": None if best is None else brief(best),
        "named": {
            str(row["run_id"]): brief(row) for row in ok if row["run_id"] in scene.PORT_NAMES
        },
    }


def tables(summary: dict[str, Any]) -> list[tuple[str, list[str], list[list[Any]]]]:
    """The best candidate and the named ports."""
    headers = ["port", "x, y, z [m]", "rotation about x [rad]", "reached", "dexterity min", "mean"]
    entries = ([("best candidate", summary["best"])] if summary["best"] else []) + list(
        summary["named"].items()
    )
    body = [
        [
            name,
            ", ".join(f"{v:.3f}" for v in row["port"][:3]),
            f"{row['port'][3]:.3f}",
            f"{row['n_reached']}/{row['n_targets']}",
            f"{row['dexterity_min']:.4f}",
            f"{row['dexterity_mean']:.4f}",
        ]
        for name, row in entries
    ]
    title = (
        f"Port placement: {summary['candidates']} candidates, {summary['full_reach']} reach every "
        f"target point, {summary['any_reach']} reach some"
    )
    return [(title, headers, body)]


def figures(rows: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Heat maps on the phantom seen from above: reachable fraction and minimum dexterity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cand = [
        r for r in rows if str(r["run_id"]).startswith("port-") and r.get("status") == "success"
    ]
    if not cand:
        return []
    x = np.array([r["port_x"] for r in cand])
    y = np.array([r["port_y"] for r in cand])
    fig, axes = plt.subplots(1, 2, figsize=(10, 5), sharey=True)
    for ax, field, label in (
        (axes[0], "reachable_fraction", "reachable fraction"),
        (axes[1], "dexterity_min", "minimum dexterity"),
    ):
        c = np.array([r.get(field) or 0.0 for r in cand])
        sc = ax.scatter(x, y, c=c, cmap="viridis", s=70, marker="s")
        fig.colorbar(sc, ax=ax, label=label)
        for name, p in zip(scene.PORT_NAMES, scene.PORT_POSITIONS, strict=True):
            ax.plot(p[0], p[1], "r+", ms=12)
            ax.annotate(name, (p[0], p[1]), color="r", xytext=(4, 4), textcoords="offset points")
        if summary["best"]:
            bx, by = summary["best"]["port"][:2]
            ax.plot(bx, by, "*", color="orange", ms=18, mec="k", label="best")
            ax.legend(loc="lower right")
        ax.set(xlabel="x [m] (along the phantom)", title=label)
    axes[0].set_ylabel("y [m] (across the arch)")
    fig.tight_layout()
    fig.savefig(out / "ports_heatmap.png", dpi=120)
    plt.close(fig)
    return [("ports_heatmap.png", "Candidate ports on the phantom (top view), named ports in red")]


__all__ = ["define", "figures", "summarise", "tables"]
