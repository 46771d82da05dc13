"""The figures of the ``ports`` study: heat maps on the phantom and over the robot bases.

``ports_heatmap.png``: the candidate ports on the phantom seen from above (at the best pair's
base), coloured by their reachable fraction and their minimum dexterity, the named ports in red
and the best port starred. ``ports_bases.png`` (with a grid of bases): each base position seen
from above, coloured by the reachable fraction and the minimum dexterity of its best port, the
best base starred.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trocar.experiments.stats import Row
from trocar.robots import scene


def draw(cand: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Write the figures into ``out``; return ``(file name, caption)`` of each.

    Args:
        cand: The candidate ports' rows at the best pair's base.
        summary: The study's summary (:func:`trocar.experiments.ports.summarise`).
        out: The figure folder.
    """
    import matplotlib

    matplotlib.use("Agg")
    written = _ports(cand, summary, out)
    if len(summary["bases"]) > 1:
        written += _bases(summary, out)
    return written


def _ports(cand: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    import matplotlib.pyplot as plt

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
    caption = "Candidate ports on the phantom (top view), named ports in red"
    if len(summary["bases"]) > 1:
        caption += ", with the robot base at the best base position"
    return [("ports_heatmap.png", caption)]


def _bases(summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    import matplotlib.pyplot as plt

    bases = [b for b in summary["bases"] if b["best"] is not None]
    if not bases:
        return []
    x = np.array([b["base"][0] for b in bases])
    y = np.array([b["base"][1] for b in bases])
    fig, axes = plt.subplots(1, 2, figsize=(10, 5), sharey=True)
    for ax, field, label in (
        (axes[0], "reachable_fraction", "reachable fraction of the best port"),
        (axes[1], "dexterity_min", "minimum dexterity of the best port"),
    ):
        c = np.array([b["best"][field] or 0.0 for b in bases])
        sc = ax.scatter(x, y, c=c, cmap="viridis", s=120, marker="s")
        fig.colorbar(sc, ax=ax, label=label)
        ax.plot(*scene.X_WB[:2, 3], "k+", ms=12)
        ax.annotate("scene base", scene.X_WB[:2, 3], xytext=(4, -12), textcoords="offset points")
        ax.plot(*summary["best_base"][:2], "*", color="orange", ms=18, mec="k", label="best")
        ax.plot(*np.asarray(scene.PORT_POSITIONS)[:, :2].T, "r+", ms=8, label="F1..F4")
        ax.legend(loc="lower right")
        ax.set(xlabel="base x [m]", title=label)
    axes[0].set_ylabel("base y [m]")
    fig.tight_layout()
    fig.savefig(out / "ports_bases.png", dpi=120)
    plt.close(fig)
    return [("ports_bases.png", "Robot base positions (top view), coloured by their best port")]


__all__ = ["draw"]
