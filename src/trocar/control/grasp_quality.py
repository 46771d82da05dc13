"""Force closure and the Ferrari-Canny epsilon of a grasp from its point contacts.

A contact i at p_i with inward unit normal n_i (pointing into the object) and Coulomb friction mu_i
transmits forces in the cone ``|f_t| <= mu_i f_n``. The cone is linearised by m edges with unit
normal component::

    f_ij = n_i + mu_i (cos(2 pi j / m) t1_i + sin(2 pi j / m) t2_i),   j = 0 .. m-1

(one edge, n_i, when mu_i = 0). Each edge gives a primitive wrench about the reference point c
(the object's centre of mass), with the torque divided by a characteristic length L [m] so that
both halves are in [N] and comparable::

    w_ij = (f_ij, (p_i - c) x f_ij / L)        in R^6

Point contacts with friction transmit no torsional moment, so a grasp is **force closure** when its
contacts can resist every wrench: the origin is strictly inside the grasp wrench space (Nguyen;
Ferrari and Canny 1992). Two grasp wrench spaces are used:

- ``"l1"``: the sum of the contacts' normal forces is at most 1 N, GWS = conv(U_ij w_ij);
- ``"linf"``: each contact's normal force is at most 1 N, GWS = sum_i conv({0} U_j w_ij) (a
  Minkowski sum; its hull is computed from the (m + 1)^n sums of one point per contact).

The **Ferrari-Canny epsilon** is the radius of the largest origin-centred ball inside the GWS, the
smallest distance from the origin to a hull facet, in [N] (normalised units: 1 N of normal force;
torques in [N] after dividing by L). It is the magnitude of the weakest disturbance wrench the
grasp resists with unit effort. 0 is reported for a grasp that is not force closure.

Facts the tests check: 2 contacts are never force closure (no force at either point has a moment
about the line through both); frictionless contacts need at least 7 (7 points to positively span
R^6); 3 non-collinear frictional contacts whose normals admit a strictly interior internal force
are; epsilon grows with mu and is invariant to rigid motions of the whole grasp; scaling the grasp
and L together leaves it unchanged; eps_l1 <= eps_linf <= n eps_l1.

MuJoCo's ``contact.frame`` (reshaped to 3 x 3) holds the normal in its first row and the tangents
in the other two; pass such frames (with the normal flipped into the object where needed) as
``directions`` to keep the cone edges attached to the contacts under rigid motions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array

#: Default number of edges of the linearised friction cone.
DEFAULT_CONE_EDGES = 8
#: Largest number of points (prod of (m_i + 1)) of the L-infinity Minkowski sum.
MAX_MINKOWSKI_POINTS = 200_000
#: Relative tolerance of the rank and interior tests (times the largest wrench norm).
RELATIVE_TOLERANCE = 1e-9

Metric = Literal["l1", "linf"]


class GraspQualityError(TrocarError, ValueError):
    """Invalid contact data or options for a grasp-quality computation."""


@dataclass(frozen=True)
class GraspQuality:
    """Force closure and Ferrari-Canny epsilon of a grasp.

    Attributes:
        force_closure: Whether the origin is strictly inside the grasp wrench space.
        epsilon: Ferrari-Canny epsilon [N] (normalised wrench units), 0 when not force closure.
        reason: Why the grasp is not force closure; empty when it is.
        metric: ``"l1"`` or ``"linf"`` (see the module docstring).
        length: The characteristic length L the torques were divided by [m].
        n_wrenches: Number of points the hull was built from.
    """

    force_closure: bool
    epsilon: float
    reason: str
    metric: Metric
    length: float
    n_wrenches: int


def _unit(v: FloatArray, name: str) -> FloatArray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise GraspQualityError(f"{name} must be nonzero vectors")
    out: FloatArray = v / norm
    return out


def _tangents(normals: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Tangent pairs (t1, t2) completing each normal to a right-handed orthonormal frame."""
    helper = np.where(
        (np.abs(normals[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    )
    t1 = _unit(np.cross(normals, helper), "normals")
    return t1, np.cross(normals, t1)


def _contact_frames(directions: npt.ArrayLike, n: int) -> FloatArray:
    d = np.asarray(directions, dtype=np.float64)
    if d.shape == (n, 3, 3):
        frames = as_float_array(d, "directions", trailing=(3, 3))
        normal = _unit(frames[:, 0], "normals")
        t1 = frames[:, 1] - np.sum(frames[:, 1] * normal, axis=-1, keepdims=True) * normal
        t1 = _unit(t1, "first tangents")
        return np.stack([normal, t1, np.cross(normal, t1)], axis=1)
    if d.shape == (n, 3):
        normal = _unit(as_float_array(d, "directions", trailing=(3,)), "normals")
        return np.stack([normal, *_tangents(normal)], axis=1)
    raise GraspQualityError(
        f"directions must be {n} normals, shape ({n}, 3), or {n} contact frames whose first row "
        f"is the normal, shape ({n}, 3, 3); got {d.shape}"
    )


def contact_wrenches(
    positions: npt.ArrayLike,
    directions: npt.ArrayLike,
    *,
    friction: float | npt.ArrayLike,
    center: npt.ArrayLike,
    length: float,
    n_edges: int = DEFAULT_CONE_EDGES,
) -> list[FloatArray]:
    """Primitive wrenches of the linearised friction cones, one array per contact.

    Args:
        positions: Contact points p_i [m], shape (n, 3), any frame.
        directions: Inward unit normals n_i, shape (n, 3), or contact frames (rows: normal,
            tangent, tangent; MuJoCo's ``contact.frame`` reshaped), shape (n, 3, 3), same frame.
        friction: Coulomb coefficient mu >= 0, one for all contacts or shape (n,).
        center: Reference point c for the torques (the object's centre of mass) [m], shape (3,).
        length: Characteristic length L > 0 dividing the torques [m].
        n_edges: Edges m >= 3 of each linearised cone.

    Returns:
        For each contact, its primitive wrenches w_ij = (f_ij, (p_i - c) x f_ij / L), shape
        (m, 6) (shape (1, 6) for a frictionless contact).

    Raises:
        GraspQualityError: Inconsistent shapes, zero normals, negative friction, ``length`` <= 0
            or ``n_edges`` < 3.
        ShapeError: ``positions`` or ``center`` has the wrong shape.
        NonFiniteError: An input holds NaN or infinity.
    """
    p = as_float_array(positions, "positions", trailing=(3,))
    if p.ndim != 2 or p.shape[0] == 0:
        raise GraspQualityError(f"positions must have shape (n, 3) with n >= 1, got {p.shape}")
    n = p.shape[0]
    c = as_float_array(center, "center", trailing=(3,))
    if c.shape != (3,):
        raise GraspQualityError(f"center must have shape (3,), got {c.shape}")
    mu = np.asarray(friction, dtype=np.float64)
    if mu.ndim == 0:
        mu = np.full(n, float(mu))
    if mu.shape != (n,) or not np.all(np.isfinite(mu)) or np.any(mu < 0.0):
        raise GraspQualityError(f"friction must be finite and >= 0, a scalar or shape ({n},)")
    if not (np.isfinite(length) and length > 0.0):
        raise GraspQualityError(f"length must be a positive number of metres, got {length!r}")
    if n_edges < 3:
        raise GraspQualityError(f"n_edges must be >= 3, got {n_edges}")
    frames = _contact_frames(directions, n)
    theta = 2.0 * np.pi * np.arange(n_edges) / n_edges
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    out = []
    for i in range(n):
        normal, t1, t2 = frames[i]
        if mu[i] == 0.0:
            forces = normal[None, :]
        else:
            forces = normal + mu[i] * (ring[:, :1] * t1 + ring[:, 1:] * t2)
        torques = np.cross(p[i] - c, forces) / length
        out.append(np.concatenate([forces, torques], axis=-1))
    return out


def _hull_epsilon(points: FloatArray) -> tuple[float, str]:
    """Smallest origin-to-facet distance of conv(points), with the reason when it is not > 0."""
    scale = float(np.max(np.linalg.norm(points, axis=-1)))
    tol = RELATIVE_TOLERANCE * max(scale, 1e-300)
    if points.shape[0] < 7:
        return 0.0, f"{points.shape[0]} primitive wrenches; at least 7 are needed to span R^6"
    singular = np.linalg.svd(points, compute_uv=False)
    rank = int(np.sum(singular > tol * np.sqrt(points.shape[0])))
    if rank < 6:
        return 0.0, (
            f"the primitive wrenches span only {rank} of 6 dimensions (2 contacts cannot resist a "
            f"torque about the line joining them; frictionless contacts give one wrench each)"
        )
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else "unknown"
        return 0.0, f"the wrench hull is degenerate (Qhull: {first})"
    # Facets: normal . x + offset <= 0 inside, unit normals; -offset is the origin's distance.
    distance = float(np.min(-hull.equations[:, -1]))
    if distance <= tol:
        return 0.0, (
            f"the origin is not strictly inside the grasp wrench space (nearest facet at "
            f"{distance:.3g} on the wrong side or on the boundary)"
        )
    return distance, ""


def _minkowski_points(wrenches: list[FloatArray]) -> FloatArray:
    count = int(np.prod([w.shape[0] + 1 for w in wrenches], dtype=np.float64))
    if count > MAX_MINKOWSKI_POINTS:
        raise GraspQualityError(
            f"the L-infinity wrench space needs {count} Minkowski sums (> {MAX_MINKOWSKI_POINTS}); "
            f"use fewer contacts or cone edges, or metric='l1'"
        )
    total = np.zeros((1, 6))
    for w in wrenches:
        options = np.concatenate([np.zeros((1, 6)), w])
        total = (total[:, None, :] + options[None, :, :]).reshape(-1, 6)
    return total


def grasp_quality(
    positions: npt.ArrayLike,
    directions: npt.ArrayLike,
    *,
    friction: float | npt.ArrayLike,
    center: npt.ArrayLike,
    length: float | None = None,
    n_edges: int = DEFAULT_CONE_EDGES,
    metric: Metric = "l1",
) -> GraspQuality:
    """Force-closure test and Ferrari-Canny epsilon of a point-contact grasp with friction.

    Args:
        positions: Contact points p_i [m], shape (n, 3).
        directions: Inward unit normals, shape (n, 3), or contact frames whose first row is the
            inward normal, shape (n, 3, 3) (see :func:`contact_wrenches`).
        friction: Coulomb coefficient mu >= 0, scalar or shape (n,).
        center: The object's centre of mass c, the torque reference point [m], shape (3,).
        length: Characteristic length L [m] dividing the torques, typically the object's largest
            radius about c. Default: the largest contact distance max_i |p_i - c|.
        n_edges: Edges m of each linearised friction cone.
        metric: ``"l1"`` (sum of normal forces <= 1) or ``"linf"`` (each normal force <= 1).

    Returns:
        The result; a grasp that is not force closure (including degenerate wrench sets that Qhull
        cannot build a 6-D hull of) has ``epsilon = 0`` and a ``reason``.

    Raises:
        GraspQualityError: Invalid inputs (see :func:`contact_wrenches`), an unknown ``metric``,
            all contacts at the centre with no ``length``, or an L-infinity space too large.
    """
    if metric not in ("l1", "linf"):
        raise GraspQualityError(f"metric must be 'l1' or 'linf', got {metric!r}")
    if length is None:
        p = as_float_array(positions, "positions", trailing=(3,))
        c = as_float_array(center, "center", trailing=(3,))
        length = float(np.max(np.linalg.norm(p - c, axis=-1), initial=0.0))
        if length <= 0.0:
            raise GraspQualityError("length cannot default: every contact is at the centre")
    wrenches = contact_wrenches(
        positions, directions, friction=friction, center=center, length=length, n_edges=n_edges
    )
    points = np.concatenate(wrenches) if metric == "l1" else _minkowski_points(wrenches)
    epsilon, reason = _hull_epsilon(points)
    return GraspQuality(
        force_closure=epsilon > 0.0,
        epsilon=epsilon,
        reason=reason,
        metric=metric,
        length=float(length),
        n_wrenches=int(points.shape[0]),
    )


__all__ = [
    "DEFAULT_CONE_EDGES",
    "MAX_MINKOWSKI_POINTS",
    "GraspQuality",
    "GraspQualityError",
    "Metric",
    "contact_wrenches",
    "grasp_quality",
]
