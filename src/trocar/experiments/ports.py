"""``ports``: port placement over candidate ports on the phantom surface and robot bases.

One run per candidate port (:func:`~trocar.experiments.reach.candidate_ports`, 120 by default)
and one per named port F1..F4 for comparison, for each robot base position (the scene's base
only, or a grid, :func:`base_grid`); each run gives the fraction of the target points (the
scenario's tip path in its port's frame, or a box) reached under the RCM with the elbow up, and
the minimum and mean dexterity (:mod:`trocar.experiments.reach`). The best (port, base) pair has
the largest reachable fraction, then the largest minimum dexterity, then the largest mean.

Study options in ``study.toml``: ``scenario``, ``n_x``, ``n_arc``, ``box`` (when given) and
``bases`` (when a grid is given: ``[[x, y, z], ...]`` [m] in W); each run's options: ``port``
(``[x, y, z, rotation about world x]``), ``box`` and ``base`` (with a grid). With a grid a run
is named ``<port>-base-<k>`` (``port-017-base-03``, ``F2-base-03``), without one ``<port>``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trocar.experiments.reach import candidate_ports
from trocar.experiments.spec import RunSpec, StudyError, StudySpec
from trocar.experiments.stats import Row
from trocar.robots import scene

#: Run-id separator between the port and the base index.
BASE_TAG = "-base-"
BaseKey = tuple[float | None, float | None, float | None]


def base_grid(xs: Sequence[float], ys: Sequence[float]) -> list[list[float]]:
    """Robot base positions ``[x, y, z]`` [m] in W on the grid ``xs`` x ``ys``.

    The bases stand at the scene's base height, turned as the scene's; x varies slowest.

    Raises:
        StudyError: ``xs`` or ``ys`` is empty, or a value is not finite.
    """
    for name, values in (("base x", xs), ("base y", ys)):
        if not values or not np.all(np.isfinite(np.asarray(values, dtype=float))):
            raise StudyError(f"{name} positions must be finite numbers [m], got {list(values)!r}")
    z = float(scene.X_WB[2, 3])
    return [[float(x), float(y), z] for x in xs for y in ys]


def define(
    *,
    scenario: str = "rp3b",
    n_x: int = 10,
    n_arc: int = 12,
    box: Sequence[float] | None = None,
    bases: Sequence[Sequence[float]] | None = None,
) -> StudySpec:
    """``n_x * n_arc`` candidate ports and the four named ones, for each base in ``bases``.

    Args:
        scenario: The scenario (its path is the target, its instrument the tool).
        n_x: Candidate positions along the phantom.
        n_arc: Candidate positions across its arch.
        box: Target box ``[x0, y0, z0, x1, y1, z1]`` [m] in W instead of the path.
        bases: Robot base positions ``[x, y, z]`` [m] in W; None: the scene's base only.
    """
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
    options: dict[str, Any] = {"scenario": scenario, "n_x": n_x, "n_arc": n_arc, **extra}
    if bases is None:
        placed = [(rid, {"port": port, **extra}) for rid, port in [*candidates, *named]]
    else:
        grid = [[float(v) for v in b] for b in bases]
        if not grid or any(len(b) != 3 for b in grid):
            raise StudyError(f"bases must be a list of [x, y, z] positions [m], got {bases!r}")
        options["bases"] = grid
        placed = [
            (f"{rid}{BASE_TAG}{j:02d}", {"port": port, **extra, "base": b})
            for j, b in enumerate(grid)
            for rid, port in [*candidates, *named]
        ]
    specs = tuple(
        RunSpec(run_id=rid, job="port", scenario=scenario, seed=0, options=opts)
        for rid, opts in placed
    )
    return StudySpec(name="ports", runs=specs, options=options)


def port_id(row: Row) -> str:
    """The port of a row's run (``port-017``, ``F2``), without its base."""
    return str(row["run_id"]).split(BASE_TAG)[0]


def base_of(row: Row) -> BaseKey:
    """The base position of a row (None entries in rows written without one)."""
    return (row.get("base_x"), row.get("base_y"), row.get("base_z"))


def _key(row: Row) -> tuple[float, float, float]:
    return (
        float(row.get("reachable_fraction") or 0.0),
        float(row.get("dexterity_min") or 0.0),
        float(row.get("dexterity_mean") or 0.0),
    )


FIELDS = ("reachable_fraction", "dexterity_min", "dexterity_mean", "n_reached", "n_targets")


def brief(row: Row) -> dict[str, Any]:
    """A row's port, base and reach (what the summary keeps of it)."""
    port = [row.get(f"port_{c}") for c in ("x", "y", "z", "rotation_x")]
    base = list(base_of(row))
    return {"run_id": row["run_id"], "port": port, "base": base, **{f: row.get(f) for f in FIELDS}}


def at_base(rows: Sequence[Row]) -> dict[str, Any]:
    """The candidates of one base: how many, how many reach everything or something, the best."""
    candidates = [row for row in rows if port_id(row).startswith("port-")]
    best = max(candidates, key=_key) if candidates else None
    return {
        "base": list(base_of(rows[0])) if rows else None,
        "candidates": len(candidates),
        "full_reach": sum(row.get("reachable_fraction") == 1.0 for row in candidates),
        "any_reach": sum((row.get("reachable_fraction") or 0) > 0 for row in candidates),
        "best": None if best is None else brief(best),
    }


def summarise(rows: Sequence[Row]) -> dict[str, Any]:
    """The best (port, base) pair, each base's best port, and the named ports at the best base.

    ``candidates``, ``full_reach``, ``any_reach`` and ``named`` are those of the best pair's
    base; ``bases`` has one entry per base (:func:`at_base`), in the order of the runs.
    """
    ok = [row for row in rows if row.get("status") == "success"]
    groups: dict[BaseKey, list[Row]] = {}
    for row in ok:
        groups.setdefault(base_of(row), []).append(row)
    bases = [at_base(group) for group in groups.values()]
    scored = [b for b in bases if b["best"] is not None]
    top = max(scored, key=lambda b: _key(b["best"])) if scored else None
    # The named ports are shown at the best pair's base (at the first base when none reaches).
    home = groups[tuple(top["base"])] if top is not None else next(iter(groups.values()), [])
    return {
        "candidates": top["candidates"] if top else 0,
        "full_reach": top["full_reach"] if top else 0,
        "any_reach": top["any_reach"] if top else 0,
        "best": top["best"] if top else None,
        "best_base": top["base"] if top else None,
        "bases": bases,
        "named": {port_id(row): brief(row) for row in home if port_id(row) in scene.PORT_NAMES},
    }


def _reach_cells(row: dict[str, Any]) -> list[str]:
    return [
        f"{row['n_reached']}/{row['n_targets']}",
        f"{row['dexterity_min']:.4f}",
        f"{row['dexterity_mean']:.4f}",
    ]


def _xyz(values: Sequence[Any]) -> str:
    return ", ".join("-" if v is None else f"{v:.3f}" for v in values[:3])


def tables(summary: dict[str, Any]) -> list[tuple[str, list[str], list[list[Any]]]]:
    """The best candidate and the named ports (at the best base); each base's best port."""
    headers = ["port", "x, y, z [m]", "rotation about x [rad]", "reached", "dexterity min", "mean"]
    entries = ([("best candidate", summary["best"])] if summary["best"] else []) + list(
        summary["named"].items()
    )
    body = [
        [name, _xyz(row["port"]), f"{row['port'][3]:.3f}", *_reach_cells(row)]
        for name, row in entries
    ]
    where = ""
    if len(summary["bases"]) > 1 and summary["best_base"] is not None:
        where = f" at the best of {len(summary['bases'])} bases ({_xyz(summary['best_base'])})"
    title = (
        f"Port placement: {summary['candidates']} candidates{where}, {summary['full_reach']} "
        f"reach every target point, {summary['any_reach']} reach some"
    )
    out = [(title, headers, body)]
    if len(summary["bases"]) > 1:
        rows = [
            [_xyz(b["base"]), b["best"]["run_id"], *_reach_cells(b["best"]), b["full_reach"]]
            for b in summary["bases"]
            if b["best"] is not None
        ]
        out.append(
            (
                "Robot base positions: the best candidate port of each",
                ["base x, y, z [m]", "best port", "reached", "dexterity min", "mean", "full"],
                rows,
            )
        )
    return out


def figures(rows: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """The heat maps of the candidate ports at the best base (see :mod:`.ports_figures`)."""
    from trocar.experiments.ports_figures import draw

    home = tuple(summary["best_base"]) if summary["best_base"] is not None else None
    cand = [
        r
        for r in rows
        if port_id(r).startswith("port-")
        and r.get("status") == "success"
        and (home is None or base_of(r) == home)
    ]
    return draw(cand, summary, out)


__all__ = [
    "BASE_TAG",
    "at_base",
    "base_grid",
    "base_of",
    "brief",
    "define",
    "figures",
    "port_id",
    "summarise",
    "tables",
]
