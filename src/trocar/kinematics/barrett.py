"""Forward and inverse kinematics of one Barrett BH8-282 finger (Barrett's data sheet).

A finger is a spread joint phi1 about z of its base frame K, then two parallel joints phi2
(proximal) and phi3 (distal) about a horizontal axis at the end of the knuckle; see
:mod:`trocar.robots.bh282` for the frames. With link lengths L = (L1, L2, L3) = (0.050, 0.070,
0.058) m and the fixed distal bend beta = 2 pi / 9, the fingertip in K is::

    r = L1 + L2 cos(phi2) + L3 cos(phi2 + phi3 + beta)
    z =      L2 sin(phi2) + L3 sin(phi2 + phi3 + beta)
    p = (r cos(phi1), r sin(phi1), z)

The inverse is the thesis' closed form with its errata corrected. The radius r is signed (a finger
closed past the vertical has r < 0), so phi1 has two candidates, atan2(p_y, p_x) with r = +rho
and the opposite direction with r = -rho (rho = |p_xy|). For each, with g = phi3 + beta and
(a, z) = (r - L1, p_z) the tip relative to the proximal joint::

    cos(g) = (a^2 + z^2 - L2^2 - L3^2) / (2 L2 L3),   g in (0, pi)  (the positive root)
    phi2   = atan2(z, a) - atan2(L3 sin(g), L2 + L3 cos(g))

The thesis wrote atan2(p_z, |p'_xy|), which loses the sign of a; the signed a is what makes the
formula valid over the whole proximal range. The candidate inside the finger's joint limits is
returned (the one with r >= 0 when both are).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from trocar.errors import UnknownNameError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.robots import bh282

#: Angles within this distance outside a joint limit count as on the limit [rad].
LIMIT_TOLERANCE = 1e-9


def finger_fk(angles: npt.ArrayLike) -> FloatArray:
    """Fingertip position in the finger base frame K.

    Args:
        angles: Joint angles (phi1, phi2, phi3) = (spread, proximal, distal) [rad], shape
            (..., 3). Joint limits are not checked.

    Returns:
        Fingertip positions p_KT [m], shape (..., 3).

    Raises:
        ShapeError: ``angles`` does not have shape (..., 3).
        NonFiniteError: ``angles`` holds NaN or infinity.
    """
    q = as_float_array(angles, "angles", trailing=(3,))
    L1, L2, L3 = bh282.LINK_LENGTHS
    phi1, phi2, phi3 = q[..., 0], q[..., 1], q[..., 2]
    g = phi2 + phi3 + bh282.DISTAL_BEND
    r = L1 + L2 * np.cos(phi2) + L3 * np.cos(g)
    z = L2 * np.sin(phi2) + L3 * np.sin(g)
    return np.stack([r * np.cos(phi1), r * np.sin(phi1), z], axis=-1)


def _planar_ik(a: FloatArray, z: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Solve the proximal and distal angles for the tip (a, z) relative to the proximal joint.

    Returns NaN where the point is out of the links' annulus.
    """
    _, L2, L3 = bh282.LINK_LENGTHS
    c = (a * a + z * z - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
    ok = np.abs(c) <= 1.0 + 1e-12
    c = np.clip(c, -1.0, 1.0)
    g = np.arctan2(np.sqrt(1.0 - c * c), c)
    phi2 = np.arctan2(z, a) - np.arctan2(L3 * np.sin(g), L2 + L3 * np.cos(g))
    phi2 = np.mod(phi2 + np.pi, 2.0 * np.pi) - np.pi
    phi3 = g - bh282.DISTAL_BEND
    return np.where(ok, phi2, np.nan), np.where(ok, phi3, np.nan)


def _clip_to_limits(values: FloatArray, lo: float, hi: float) -> FloatArray:
    """Clip values within LIMIT_TOLERANCE of [lo, hi]; NaN outside."""
    inside = (values >= lo - LIMIT_TOLERANCE) & (values <= hi + LIMIT_TOLERANCE)
    return np.where(inside, np.clip(values, lo, hi), np.nan)


def finger_ik(p: npt.ArrayLike, *, finger: int = 1) -> FloatArray:
    """Joint angles that put the fingertip of a finger at a point of its base frame.

    Args:
        p: Fingertip targets p_KT in the finger base frame [m], shape (..., 3).
        finger: 1, 2 or 3; selects the spread range (finger 1: [0, pi], finger 2: [-pi, 0],
            finger 3: fixed at 0). Proximal and distal ranges are those of
            :mod:`trocar.robots.bh282`.

    Returns:
        Joint angles (phi1, phi2, phi3) [rad], shape (..., 3); a row is NaN where no angles
        inside the joint limits reach the target. On the spread axis (rho = 0) phi1 is 0, or the
        end of the spread range nearest to 0.

    Raises:
        ShapeError: ``p`` does not have shape (..., 3).
        NonFiniteError: ``p`` holds NaN or infinity.
        UnknownNameError: ``finger`` is not 1, 2 or 3.
    """
    if finger not in (1, 2, 3):
        raise UnknownNameError(f"finger must be 1, 2 or 3, got {finger!r}")
    target = as_float_array(p, "p", trailing=(3,))
    L1 = float(bh282.LINK_LENGTHS[0])
    s_lo, s_hi = (float(v) for v in bh282.FINGER_SPREAD_RANGES[finger - 1])
    x, y, z = target[..., 0], target[..., 1], target[..., 2]
    rho = np.hypot(x, y)
    # On the spread axis the direction is free: use the admissible spread nearest to zero.
    free = float(np.clip(0.0, s_lo, s_hi))
    best = np.full((*target.shape[:-1], 3), np.nan)
    for sign in (1.0, -1.0):
        phi1 = np.where(rho > 0.0, np.arctan2(sign * y, sign * x), free)
        if sign < 0.0:
            phi1 = np.where(rho > 0.0, phi1, np.nan)
        # atan2 is in (-pi, pi]; the same direction may be admissible one turn away.
        phi1 = np.where(phi1 > s_hi + LIMIT_TOLERANCE, phi1 - 2.0 * np.pi, phi1)
        phi1 = np.where(phi1 < s_lo - LIMIT_TOLERANCE, phi1 + 2.0 * np.pi, phi1)
        phi1 = _clip_to_limits(phi1, s_lo, s_hi)
        phi2, phi3 = _planar_ik(sign * rho - L1, z)
        phi2 = _clip_to_limits(phi2, *(float(v) for v in bh282.PROXIMAL_RANGE))
        phi3 = _clip_to_limits(phi3, *(float(v) for v in bh282.DISTAL_RANGE))
        candidate = np.stack([phi1, phi2, phi3], axis=-1)
        valid = np.asarray(
            np.isfinite(candidate).all(axis=-1) & ~np.isfinite(best).all(axis=-1), dtype=np.bool_
        )
        best = np.where(valid[..., None], candidate, best)
    return best


def _clip_one(value: float, lo: float, hi: float) -> float:
    """:func:`_clip_to_limits` of one value."""
    if lo - LIMIT_TOLERANCE <= value <= hi + LIMIT_TOLERANCE:
        return min(max(value, lo), hi)
    return math.nan


def finger_ik_one(p: FloatArray, finger: int) -> tuple[float, float, float]:
    """:func:`finger_ik` of one finite target ``p`` (3,) [m] of finger 1, 2 or 3, unvalidated.

    The same operations on the one point (numpy's ``hypot``, ``arctan2``, ``sin``, ``cos`` and
    ``mod``, so that the bits are those of :func:`finger_ik`) without its broadcasting, for the
    finger force loops that solve one point per finger and tick. A NaN triple: no solution.
    """
    _, L2, L3 = (float(v) for v in bh282.LINK_LENGTHS)
    L1 = float(bh282.LINK_LENGTHS[0])
    s_lo, s_hi = (float(v) for v in bh282.FINGER_SPREAD_RANGES[finger - 1])
    p_lo, p_hi = (float(v) for v in bh282.PROXIMAL_RANGE)
    d_lo, d_hi = (float(v) for v in bh282.DISTAL_RANGE)
    x, y, z = (float(v) for v in p)
    rho = float(np.hypot(x, y))
    free = float(np.clip(0.0, s_lo, s_hi))
    for sign in (1.0, -1.0):
        if rho > 0.0:
            phi1 = float(np.arctan2(sign * y, sign * x))
        else:
            phi1 = free if sign > 0.0 else math.nan
        if phi1 > s_hi + LIMIT_TOLERANCE:
            phi1 = phi1 - 2.0 * np.pi
        if phi1 < s_lo - LIMIT_TOLERANCE:
            phi1 = phi1 + 2.0 * np.pi
        phi1 = _clip_one(phi1, s_lo, s_hi)
        a = sign * rho - L1
        c = (a * a + z * z - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
        if not (abs(c) <= 1.0 + 1e-12):
            continue
        c = min(max(c, -1.0), 1.0)
        g = float(np.arctan2(math.sqrt(1.0 - c * c), c))
        phi2 = float(np.arctan2(z, a) - np.arctan2(L3 * np.sin(g), L2 + L3 * np.cos(g)))
        phi2 = float(np.mod(phi2 + np.pi, 2.0 * np.pi) - np.pi)
        phi3 = g - bh282.DISTAL_BEND
        q = (phi1, _clip_one(phi2, p_lo, p_hi), _clip_one(phi3, d_lo, d_hi))
        if all(math.isfinite(v) for v in q):
            return q
    return (math.nan, math.nan, math.nan)


__all__ = ["LIMIT_TOLERANCE", "finger_fk", "finger_ik", "finger_ik_one"]
