"""The paper's own RCM metric, recomputed from our logs to show why its Table I is optimistic.

The original code measured the distance from the trocar point to a *plane* instead of to the
shaft *line*: the plane that holds the shaft axis and the world x axis (its fulcrum coordinates
were taken along world x with a hard-coded offset). The true error is the vector from the shaft
line to the fulcrum, ``e = (I - x x^T)(O_F - p)`` with ``x`` the unit shaft direction and ``p``
a point of the shaft; its length is ``e_rcm``. The plane through the line and world x has the
unit normal ``n = (x cross e_x) / |x cross e_x|``, and the distance of ``O_F`` to it is

    e_paper = |n . (O_F - p)| = |n . e|,

one component of ``e``: the component of ``e`` along world x (for shafts that pivot in the world
y-z plane, as at the paper's ports, which are rotations about world x) is never seen. So
``e_paper <= e_rcm`` always, with equality only when the error lies along ``n``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import PIVOTING, statistics
from trocar.results.series import TimeSeries

#: The world axis that the paper's plane contains.
E_X = np.array([1.0, 0.0, 0.0])


def paper_rcm_metric(O_F: npt.ArrayLike, p: npt.ArrayLike, x_hat: npt.ArrayLike) -> FloatArray:
    """The paper's one-component RCM metric [m] (see the module docstring).

    Args:
        O_F: Fulcrum points (..., 3) [m] in W.
        p: Points on the shaft axis (..., 3) [m] in W (the tip).
        x_hat: Shaft directions (..., 3) in W (normalised here).

    Returns:
        ``|n . (O_F - p)|`` (...,) [m], NaN where the shaft is parallel to world x (no plane).
    """
    o = np.asarray(O_F, dtype=np.float64)
    q = np.asarray(p, dtype=np.float64)
    x = np.asarray(x_hat, dtype=np.float64)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    n = np.cross(x, E_X)
    size = np.linalg.norm(n, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.where(size > 1e-12, n / size, np.nan)
    return np.asarray(np.abs(np.einsum("...i,...i->...", n, o - q)))


def paper_metric_of(ts: TimeSeries) -> dict[str, Any]:
    """Statistics of the paper's metric while pivoting and while still (as ``rcm`` in a summary).

    Args:
        ts: A run's time series (``tip_*``, ``axis_*``, ``fulcrum_*`` columns).

    Returns:
        ``{"pivoting": {mean_m, std_m, max_m, n}, "still": {...}}``.
    """
    stack = {
        name: np.stack([ts[f"{name}_{c}"] for c in "xyz"], axis=1)
        for name in ("tip", "axis", "fulcrum")
    }
    e = paper_rcm_metric(stack["fulcrum"], stack["tip"], stack["axis"])
    return {
        "pivoting": statistics(e[ts.in_phases(PIVOTING)]),
        "still": statistics(e[ts.phase == "still"]),
    }


__all__ = ["paper_metric_of", "paper_rcm_metric"]
