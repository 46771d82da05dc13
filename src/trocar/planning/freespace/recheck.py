"""Dense re-check of a timed path with a bound on the Cartesian motion between checks.

**Displacement bound.** A point p rigidly attached distal to joint j moves, when only q_j turns
by dq_j, along a circle about joint j's axis of radius ``dist(p, axis_j) <= |p - o_j|`` with
``o_j`` the origin of DH frame j (on the axis). When all joints move along any joint path with
total variations ``TV_j``, the point's path has length at most ``sum_j TV_j r_j`` with
``r_j = max |p - o_j|`` over the points distal to joint j, and its displacement (a chord) is
shorter still. For the iiwa (all DH ``a = 0``) the origins sit on the shoulder (frames 1, 2), the
elbow (3, 4) and the wrist centre (5, 6, 7), so with a carried point at most ``lever`` from the
flange

    r_1 = r_2 = D_SE + D_EW + D_WF + lever,  r_3 = r_4 = D_EW + D_WF + lever,
    r_5 = r_6 = r_7 = D_WF + lever,

which also covers the links' own surfaces (every link geometry lies within 0.28 m of its frame
origin, closer than the lever's end). Between samples a time apart ``dt`` of a trajectory with
``|qdd_j| <= a_j``, a joint can reverse at most once in the interval, so
``TV_j <= |dq_j| + a_j dt^2 / 4``.

**Re-check.** The timed path is sampled on a base grid fine enough that every base interval's
bound is at most ``step``; check states are then picked greedily from it so that the bound
between consecutive checks stays <= ``step``. Every check state must have a clearance >= the
re-check floor; between checks no point moves more than ``step``, and two points approach each
other by at most ``step`` (each is within ``step / 2`` of where it was at the nearer check), so
the clearance along the whole path is at least the smallest checked clearance less ``step``.
Joint limits and the manipulability floor are tested on every base sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import manipulability
from trocar.planning.freespace.timed import TimedPath
from trocar.planning.freespace.validity import StateValidity, limit_violation
from trocar.robots import iiwa14

# Base grid period of the first pass [s]; refined when an interval's bound exceeds the step.
_BASE_PERIOD_S = 1e-3


def displacement_radii(lever: float) -> FloatArray:
    """The radii ``r_j`` [m] (7,) of the module docstring for a carried point ``lever`` [m] away."""
    wrist = iiwa14.D_WF + lever
    elbow = iiwa14.D_EW + wrist
    shoulder = iiwa14.D_SE + elbow
    return np.array([shoulder, shoulder, elbow, elbow, wrist, wrist, wrist])


def displacement_bound(dq: FloatArray, radii: FloatArray) -> FloatArray:
    """``sum_j |dq_j| r_j`` [m]: the most any arm point moves for joint changes dq (..., 7)."""
    return np.asarray(np.abs(dq) @ radii)


@dataclass(frozen=True)
class RecheckResult:
    """Outcome of :func:`recheck`.

    Attributes:
        passed: Whether every check state is valid.
        reason: What failed ("" when passed), with the time and the value.
        checks: Number of states given to the collision checker.
        min_clearance_m: Smallest clearance over the check states [m] (up to the first failure).
        max_step_m: Largest displacement bound between consecutive check states [m].
        t: Times of the check states [s] (checks,).
    """

    passed: bool
    reason: str
    checks: int
    min_clearance_m: float
    max_step_m: float
    t: FloatArray


def _base_grid(
    path: TimedPath, radii: FloatArray, step: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Base times, their configurations and cumulative bound, every interval's bound <= step.

    The first period follows from the largest bound speed ``sum_j |qd_j| r_j`` at 1 ms samples
    (so that one pass usually suffices); it is refined until every interval's bound fits.
    """
    accel = np.asarray(path.joint_acceleration)
    coarse = np.linspace(0.0, path.duration, max(2, int(np.ceil(path.duration / _BASE_PERIOD_S))))
    speed = float(displacement_bound(path.sample(coarse)[1], radii).max(initial=0.0))
    period = min(_BASE_PERIOD_S, 0.8 * step / speed) if speed > 0.0 else _BASE_PERIOD_S
    for _ in range(8):
        n = max(2, int(np.ceil(path.duration / period)) + 1)
        t = np.linspace(0.0, path.duration, n)
        q = path.sample(t)[0]
        dt = t[1] - t[0] if n > 1 else 0.0
        # Total variation of each joint over an interval: |dq| + a dt^2 / 4 (one reversal).
        bound = displacement_bound(np.diff(q, axis=0), radii) + (accel * dt**2 / 4) @ radii
        worst = float(bound.max(initial=0.0))
        if worst <= step:
            return t, q, np.concatenate([[0.0], np.cumsum(bound)])
        period = dt * step / worst * 0.9
    raise AssertionError("the re-check grid did not converge")  # pragma: no cover


def _pick(cumulative: FloatArray, step: float) -> FloatArray:
    """Indices into the base grid, greedily, so consecutive picks are <= step apart in bound."""
    picks = [0]
    last = cumulative.size - 1
    while picks[-1] < last:
        nxt = int(np.searchsorted(cumulative, cumulative[picks[-1]] + step, side="right")) - 1
        picks.append(max(nxt, picks[-1] + 1))
    return np.asarray(picks)


def recheck(
    path: TimedPath, validity: StateValidity, *, lever: float, step: float, floor: float
) -> RecheckResult:
    """Re-check a timed path densely (see the module docstring).

    Args:
        path: The timed path the robot will follow.
        validity: The planner's validity (its checker, its manipulability floor).
        lever: Farthest carried point from the flange [m].
        step: Largest displacement between check states [m].
        floor: Smallest clearance accepted at a check state [m].

    Returns:
        The result; it stops at the first invalid state.
    """
    radii = displacement_radii(lever)
    t_base, q_base, cumulative = _base_grid(path, radii, step)
    outside = ((q_base < iiwa14.Q_MIN) | (q_base > iiwa14.Q_MAX)).any(axis=1)
    if outside.any():
        k = int(np.argmax(outside))
        reason = f"at t = {t_base[k]:.3f} s {limit_violation(q_base[k])}"
        return RecheckResult(False, reason, 0, np.nan, 0.0, t_base[:0])
    manip = manipulability(q_base)
    low = int(np.argmin(manip))
    if manip[low] < validity.floor:
        reason = (
            f"manipulability {manip[low]:.2e} < floor {validity.floor:.2e} at t = "
            f"{t_base[low]:.3f} s"
        )
        return RecheckResult(False, reason, 0, np.nan, 0.0, t_base[:0])
    picks = _pick(cumulative, step)
    steps = np.diff(cumulative[picks])
    smallest = np.inf
    checker = validity.checker
    for n, i in enumerate(picks):
        q = np.ascontiguousarray(q_base[i])
        # is_valid(q, c) holds exactly when clearance(q) >= c: a state no closer than the
        # smallest clearance so far can neither lower it nor fail, and is not measured.
        if np.isfinite(smallest) and checker.is_valid(q, smallest):
            continue
        d = float(checker.clearance(q))
        smallest = min(smallest, d)
        if d < floor:
            reason = f"clearance {d * 1e3:.2f} mm < {floor * 1e3:.2f} mm at t = {t_base[i]:.3f} s"
            return RecheckResult(
                False,
                reason,
                n + 1,
                smallest,
                float(steps.max(initial=0.0)),
                t_base[picks[: n + 1]],
            )
    return RecheckResult(
        True, "", int(picks.size), smallest, float(steps.max(initial=0.0)), t_base[picks]
    )
