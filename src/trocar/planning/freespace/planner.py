"""Free-space motion planning: search, shortcut, time, re-check (:func:`plan_free`).

For a start and a goal configuration [rad] the planner

1. rejects what no search can fix, each with its own reason: a start or goal outside the joint
   limits, an invalid start or goal (collision or too close, with the closest pair when the
   checker names it, or a manipulability under the floor), and start and goal on opposite sides
   of the elbow singularity ``q4 = 0`` (every joint path between them passes ``q4 = 0``, where
   the manipulability is 0);
2. runs up to ``1 + retries`` tries with the seeds ``seed, seed + 1, ...``: OMPL's search and
   shortcutting (:mod:`~trocar.planning.freespace.search`), the time parameterisation
   (:mod:`~trocar.planning.freespace.timed`) and the dense re-check of the timed path
   (:mod:`~trocar.planning.freespace.recheck`); a timed path that fails the re-check is rebuilt
   with spline knots twice and then four times closer (it follows the checked edges more
   closely) before the try is given up.

Path lengths are joint-space L2 lengths [rad]: ``path_length_rad`` of the timed path (its
re-check states), ``straight_length_rad = |goal - start|``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.forward import validate_q
from trocar.planning.freespace.options import FreeSpaceError, FreeSpaceOptions, PlannerName
from trocar.planning.freespace.recheck import RecheckResult, recheck
from trocar.planning.freespace.search import search
from trocar.planning.freespace.timed import TimedPath, time_parameterise
from trocar.planning.freespace.validity import (
    ClearanceChecker,
    StateValidity,
    elbow_sides_differ,
    limit_violation,
)

# Knot-gap divisors of the re-parameterisations after a failed re-check.
_REPAIR_DIVISORS = (1.0, 2.0, 4.0)


@dataclass(frozen=True)
class FreeSpacePlan:
    """Result of :func:`plan_free`; ``success`` False with a ``reason`` when there is no plan.

    Attributes:
        success: Whether a timed, re-checked path was found.
        reason: Why not ("" on success): ``start ...``/``goal ...`` (outside the joint limits,
            in collision, too close, under the manipulability floor), ``start and goal on
            opposite sides of the elbow singularity ...``, ``no_path ...`` (every try exhausted
            its budget) or ``re-check failed ...``.
        planner: The planner used.
        waypoints: The simplified path [rad] (m, 7) from exactly the start to exactly the goal
            (empty on failure).
        trajectory: The timed path the robot follows (None on failure).
        planning_time_s: Search, simplification and time parameterisation over all tries [s].
        min_clearance_m: Smallest clearance over the re-check states [m] (NaN when none ran).
        path_length_rad: Joint-space length of the timed path [rad] (NaN on failure).
        straight_length_rad: ``|goal - start|`` [rad].
        checks: Re-check states of the returned path (of the last re-check on failure).
        tries: Searches run.
        direct: Whether the straight edge was valid (no search was needed).
        recheck_s: Time of the re-checks [s] (not part of ``planning_time_s``).
    """

    success: bool
    reason: str
    planner: PlannerName
    waypoints: FloatArray
    trajectory: TimedPath | None
    planning_time_s: float
    min_clearance_m: float
    path_length_rad: float
    straight_length_rad: float
    checks: int
    tries: int
    direct: bool = False
    recheck_s: float = 0.0


def _failed(
    reason: str, options: FreeSpaceOptions, straight: float, **extra: object
) -> FreeSpacePlan:
    values: dict[str, object] = {
        "planning_time_s": 0.0,
        "min_clearance_m": np.nan,
        "checks": 0,
        "tries": 0,
    }
    values.update(extra)
    return FreeSpacePlan(
        success=False,
        reason=reason,
        planner=options.planner,
        waypoints=np.empty((0, 7)),
        trajectory=None,
        path_length_rad=np.nan,
        straight_length_rad=straight,
        **values,  # type: ignore[arg-type]
    )


def _endpoint_reason(start: FloatArray, goal: FloatArray, validity: StateValidity) -> str:
    for name, q in (("goal", goal), ("start", start)):
        violation = limit_violation(q)
        if violation:
            return f"{name} outside the joint limits: {violation}"
    for name, q in (("start", start), ("goal", goal)):
        why = validity.why_invalid(q)
        if why:
            return f"{name} invalid: {why}"
    if elbow_sides_differ(start, goal):
        return (
            f"start and goal on opposite sides of the elbow singularity q4 = 0 (q4 = "
            f"{start[3]:.3f}, {goal[3]:.3f} rad): every path between them passes q4 = 0, "
            "where the manipulability is 0"
        )
    return ""


def plan_free(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    checker: ClearanceChecker,
    *,
    options: FreeSpaceOptions | None = None,
) -> FreeSpacePlan:
    """Plan a collision-free, timed joint trajectory from start to goal (see the module).

    Args:
        start: Start configuration [rad] (7,).
        goal: Goal configuration [rad] (7,).
        checker: The collision checker (``clearance(q)``, ``is_valid(q, clearance)``).
        options: Settings; default :class:`FreeSpaceOptions`.

    Returns:
        The plan. It fails (``success`` False) with a reason for invalid or unreachable goals.

    Raises:
        ShapeError: start or goal is not 7 numbers.
        NonFiniteError: start or goal holds NaN or infinity.
        FreeSpaceError: options is not a :class:`FreeSpaceOptions`.
    """
    o = FreeSpaceOptions() if options is None else options
    if not isinstance(o, FreeSpaceOptions):
        raise FreeSpaceError(f"options must be a FreeSpaceOptions, got {type(o).__name__}")
    q0 = np.array(validate_q(start, "start"), dtype=np.float64).reshape(-1)
    q1 = np.array(validate_q(goal, "goal"), dtype=np.float64).reshape(-1)
    if q0.size != 7 or q1.size != 7:
        raise FreeSpaceError("start and goal must each be one configuration of 7 joints [rad]")
    straight = float(np.linalg.norm(q1 - q0))
    validity = StateValidity(
        checker, clearance=o.clearance, manipulability_floor=o.manipulability_floor
    )
    reason = _endpoint_reason(q0, q1, validity)
    if reason:
        return _failed(reason, o, straight)
    planning_s = recheck_s = 0.0
    last: RecheckResult | None = None
    direct = True
    for tries in range(1, o.retries + 2):
        found = search(
            q0,
            q1,
            validity,
            direct=direct,
            planner=o.planner,
            budget_s=o.budget_s,
            seed=o.seed + tries - 1,
            step=o.range,
            resolution=o.resolution,
            max_checks=o.max_checks,
        )
        planning_s += found.search_s + found.simplify_s
        if not found.found:
            continue
        for divisor in _REPAIR_DIVISORS:
            t0 = time.perf_counter()
            timed = time_parameterise(
                found.waypoints,
                joint_speed=o.joint_speed,
                joint_acceleration=o.joint_acceleration,
                max_gap=o.max_gap / divisor,
            )
            t1 = time.perf_counter()
            planning_s += t1 - t0
            if timed is None:
                continue
            last = recheck(
                timed, validity, lever=o.lever_m, step=o.recheck_step_m, floor=o.recheck_floor
            )
            recheck_s += time.perf_counter() - t1
            if last.passed:
                q = timed.sample(last.t)[0]
                return FreeSpacePlan(
                    success=True,
                    reason="",
                    planner=o.planner,
                    waypoints=found.waypoints,
                    trajectory=timed,
                    planning_time_s=planning_s,
                    min_clearance_m=last.min_clearance_m,
                    path_length_rad=float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()),
                    straight_length_rad=straight,
                    checks=last.checks,
                    tries=tries,
                    direct=found.direct,
                    recheck_s=recheck_s,
                )
            if found.direct:
                direct = False  # the straight edge failed finer checks: search from now on
                break
    tries = o.retries + 1
    if last is None:
        reason = f"no_path: {tries} tries of {o.budget_s:g} s each found no path"
        return _failed(reason, o, straight, planning_time_s=planning_s, tries=tries)
    return _failed(
        f"re-check failed: {last.reason}",
        o,
        straight,
        planning_time_s=planning_s,
        tries=tries,
        checks=last.checks,
        min_clearance_m=last.min_clearance_m,
        recheck_s=recheck_s,
    )
