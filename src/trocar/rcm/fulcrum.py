"""The fulcrum effect and the estimation of a fulcrum from several tool axes."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError
from trocar.geometry.arrays import FloatArray, as_float_array


def fulcrum_effect(p_F_tip: npt.ArrayLike, length: float) -> FloatArray:
    """Outside point of the tool for a tip point inside the body (the fulcrum effect).

    With the tip at ``p`` (in {F}, ``r = |p|``) and the point at distance ``L`` from the tip along
    the tool, ``p_out = ((r - L) / r) p``: collinear with the fulcrum, on the other side when
    ``r < L``, and ``|p_out| = |L - r|``. A straight tip line maps to a curve outside, except a
    line through the fulcrum (pure insertion).

    Args:
        p_F_tip: Tip points (..., 3) [m], nonzero.
        length: Distance ``L`` [m] from the tip to the outside point.
    """
    p = as_float_array(p_F_tip, "p_F_tip", trailing=(3,))
    r = np.linalg.norm(p, axis=-1, keepdims=True)
    if np.any(r < 1e-12):
        raise ShapeError("p_F_tip must not be the fulcrum itself (|p| < 1e-12 m)")
    return np.asarray((r - length) / r * p)


def estimate_fulcrum(points: npt.ArrayLike, directions: npt.ArrayLike) -> FloatArray:
    """Least-squares point nearest to several lines (Dong and Morel, ICRA 2016).

    Minimises ``sum_i |(I - d_i d_i^T)(x - p_i)|^2``, whose normal equations are
    ``(sum_i P_i) x = sum_i P_i p_i`` with the projectors ``P_i = I - d_i d_i^T``.

    Args:
        points: A point on each line (N, 3) [m], N >= 2.
        directions: Line directions (N, 3), normalised here.

    Returns:
        The estimated fulcrum (3,) [m].

    Raises:
        ShapeError: Fewer than 2 lines, or all lines parallel (the estimate is undefined).
    """
    p = as_float_array(points, "points", trailing=(3,))
    d = as_float_array(directions, "directions", trailing=(3,))
    if p.ndim != 2 or p.shape != d.shape or p.shape[0] < 2:
        raise ShapeError(
            f"need N >= 2 points and directions of shape (N, 3), got {p.shape}, {d.shape}"
        )
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    P = np.eye(3) - d[:, :, None] * d[:, None, :]
    A = P.sum(axis=0)
    if np.linalg.cond(A) > 1e12:
        raise ShapeError("the lines are (nearly) parallel: their nearest point is undefined")
    return np.asarray(np.linalg.solve(A, np.einsum("nij,nj->i", P, p)))
