"""Joint-limit-feasible arm angles (Shimizu et al. 2008; Faria et al. 2018).

For a fixed pose and global configuration every joint angle is a closed-form function of psi
(:mod:`trocar.kinematics.redundancy`):

- tangent type (q1, q3, q5, q7): ``q = atan2(n(psi), d(psi))`` with ``n``, ``d`` of the form
  ``a sin psi + b cos psi + c``;
- cosine type (q2, q6): ``cos q = a sin psi + b cos psi + c`` with ``sign(q)`` fixed by the
  configuration.

A joint meets a limit ``l`` where ``n cos l - d sin l = 0`` (tangent type) or ``cos q = cos l``
(cosine type): both are ``A sin psi + B cos psi + C = 0``, solved exactly as
``psi = atan2(A, B) +- arccos(-C / hypot(A, B))``. Singular arm angles, where ``n = d = 0`` and a
tangent-type joint jumps, solve every such equation and are therefore among the roots too. So
between consecutive roots each joint angle is continuous and never crosses a limit, and one
evaluation at the midpoint of each sub-interval decides it. q4 does not depend on psi.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.so3 import rot_y
from trocar.kinematics.redundancy import shoulder_coefficients, wrist_geometry
from trocar.robots import iiwa14

# (joint index, "s" shoulder or "w" wrist, numerator element, denominator element, sign of d).
_TANGENT = (
    (0, "s", (1, 2), (0, 2), 1.0),
    (2, "s", (2, 1), (2, 0), -1.0),
    (4, "w", (1, 2), (0, 2), 1.0),
    (6, "w", (2, 1), (2, 0), -1.0),
)
_COSINE = ((1, "s"), (5, "w"))


def _coefficients(coeff: dict[str, FloatArray], part: str, element: tuple[int, int]) -> FloatArray:
    """(a, b, c) of the element ``a sin psi + b cos psi + c`` of R_03 ("s") or R_47 ("w")."""
    i, j = element
    return np.asarray(coeff[part][:, i, j])


def _roots(A: float, B: float, C: float) -> list[float]:
    """Solutions psi in [-pi, pi] of ``A sin psi + B cos psi + C = 0``."""
    rho = float(np.hypot(A, B))
    if rho <= 1e-15 or abs(C) > rho:
        return []
    phi = float(np.arctan2(A, B))
    delta = float(np.arccos(np.clip(-C / rho, -1.0, 1.0)))
    return [float((x + np.pi) % (2 * np.pi) - np.pi) for x in (phi + delta, phi - delta)]


def _joint_angles(
    coeffs: dict[tuple[int, str], FloatArray], g2: float, g6: float, q4: float, psi: FloatArray
) -> FloatArray:
    """Joint angles at arm angles ``psi``, shape (len(psi), 7)."""
    basis = np.stack([np.sin(psi), np.cos(psi), np.ones_like(psi)])
    q = np.full((psi.size, 7), q4)
    for joint, _part, _num, _den, d_sign in _TANGENT:
        g = g2 if joint < 3 else g6
        n = coeffs[(joint, "n")] @ basis
        d = coeffs[(joint, "d")] @ basis
        q[:, joint] = np.arctan2(g * n, g * d_sign * d)
    for joint, _part in _COSINE:
        g = g2 if joint < 3 else g6
        q[:, joint] = g * np.arccos(np.clip(coeffs[(joint, "c")] @ basis, -1.0, 1.0))
    return q


def psi_feasible(
    X_BE: npt.ArrayLike,
    gc: npt.ArrayLike,
    *,
    q_min: npt.ArrayLike | None = None,
    q_max: npt.ArrayLike | None = None,
) -> FloatArray:
    """Intervals of arm angles in [-pi, pi] where one configuration stays inside the joint limits.

    Args:
        X_BE: One flange pose in the base frame, shape (4, 4).
        gc: Signs of (q2, q4, q6) of the global configuration, shape (3,), entries +1 or -1.
        q_min: Lower joint bounds [rad] (7,), default the joint limits. Tighter bounds express
            other constraints: ``|q2| <= pi/2`` is the elbow-up constraint.
        q_max: Upper joint bounds [rad] (7,), default the joint limits.

    Returns:
        Array of shape (K, 2): disjoint closed intervals ``[lo, hi]`` in increasing order
        (K = 0 when the pose is out of reach or q4 violates its limit). An interval that wraps
        through psi = +-pi appears as two intervals ending at -pi and at pi.

    Raises:
        ShapeError: Wrong shapes, or ``gc`` entries other than +-1.
        NonFiniteError: Non-finite input.
    """
    X = as_float_array(X_BE, "X_BE", trailing=(4, 4))
    signs = as_float_array(gc, "gc", trailing=(3,))
    if X.shape != (4, 4) or signs.shape != (3,):
        raise ShapeError(
            f"psi_feasible takes one pose (4, 4) and gc (3,), got {X.shape}, {signs.shape}"
        )
    if not np.all(np.abs(signs) == 1.0):
        raise ShapeError(f"gc entries must be +1 or -1, got {signs.tolist()}")
    lo = iiwa14.Q_MIN if q_min is None else as_float_array(q_min, "q_min", trailing=(7,))
    hi = iiwa14.Q_MAX if q_max is None else as_float_array(q_max, "q_max", trailing=(7,))
    if lo.shape != (7,) or hi.shape != (7,) or np.any(lo > hi):
        raise ShapeError("q_min and q_max must have shape (7,) with q_min <= q_max")
    g2, g4, g6 = (float(v) for v in signs)
    x_sw, q4_abs, reachable = wrist_geometry(np.ascontiguousarray(X))
    q4 = g4 * q4_abs
    if not reachable or not lo[3] <= q4 <= hi[3]:
        return np.zeros((0, 2))
    shoulder = shoulder_coefficients(x_sw, q4, g2)
    # R_47(psi) = Ry(q4) R_03(psi)^T R_07: the same linear form with A_w = Ry(q4) A_s^T R_07 ...
    wrist = rot_y(q4) @ np.swapaxes(shoulder, -1, -2) @ X[:3, :3]
    coeff = {"s": shoulder, "w": wrist}

    coeffs: dict[tuple[int, str], FloatArray] = {}
    critical = [-np.pi, np.pi]
    for joint, part, num, den, d_sign in _TANGENT:
        n = _coefficients(coeff, part, num)
        d = d_sign * _coefficients(coeff, part, den)
        coeffs[(joint, "n")], coeffs[(joint, "d")] = n, d_sign * d
        for limit in (lo[joint], hi[joint]):
            A, B, C = n * np.cos(limit) - d * np.sin(limit)
            critical += _roots(A, B, C)
    for joint, part in _COSINE:
        a = _coefficients(coeff, part, (2, 2))
        coeffs[(joint, "c")] = a
        g = g2 if joint < 3 else g6
        # q = g acos(c): the bounds on |q| that matter for this sign, as values of c.
        for bound in (lo[joint], hi[joint]):
            if g * bound >= 0.0:
                critical += _roots(a[0], a[1], a[2] - np.cos(bound))

    edges = np.unique(np.clip(critical, -np.pi, np.pi))
    mid = 0.5 * (edges[:-1] + edges[1:])
    q = _joint_angles(coeffs, g2, g6, q4, mid)
    keep = np.all((q >= lo) & (q <= hi), axis=1)
    keep[:] = keep & (edges[1:] > edges[:-1])
    intervals: list[list[float]] = []
    for lo, hi, ok in zip(edges[:-1], edges[1:], keep, strict=True):
        if not ok:
            continue
        if intervals and intervals[-1][1] == lo:
            intervals[-1][1] = float(hi)
        else:
            intervals.append([float(lo), float(hi)])
    return np.array(intervals, dtype=np.float64).reshape(-1, 2)
