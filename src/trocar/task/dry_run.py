"""Dry run of the physics task: every phase planned as the physics run plans it, nothing simulated.

:func:`dry_run` plans, in the order of :func:`~trocar.task.physics.physics_phases` and without a
:class:`~trocar.sim.world.World`:

- **pick**: the top-down grasp of the scenario's ``[pick] instrument`` from its pose ``X_WI``
  where ``[table]`` puts it (:func:`trocar.scenario.table.instrument_poses`, the commanded pose:
  no physics settles it and no camera sees it; without ``[table]`` placements the scene's
  :data:`trocar.robots.scene.X_WI`) on the elbow side of the start pose, and the free-space move
  home -> pregrasp at :data:`~trocar.task.phases.pick.PICK_SPEED_FRACTION` of the joint speed
  limits;
- **transport**: the port task (:func:`~trocar.task.plans.plan_task`) from the lift pose with the
  nominal tool-in-hand transform of that grasp, ``X_EI = (X_WB fk(q_grasp))^-1 X_WI`` (the
  instrument's body in the flange frame when the hand closes on it where it lies), trying the rolls
  of :data:`~trocar.task.plans.ROLL_OFFSETS`; then the free-space move lift -> approach start with
  the instrument held;
- **approach .. retraction**: the task re-planned from the approach start with the roll chosen, as
  the physics run does above the port (with the nominal grasp its approach is a move of length 0);
- **place**: :func:`~trocar.planning.grasp.plan_place` back at ``X_WI`` from the retraction's end,
  and the free-space move there with the instrument held;
- **home**: the free-space move from above the place back to the start pose, hand open.

Free-space moves are planned by :func:`~trocar.planning.freespace.plan_free` with the options of
the physics run's moves (seed ``scenario.seed`` plus
:data:`~trocar.task.freespace.MOVE_SEEDS` of the phase, the scenario's joint limits, the levers
of :mod:`trocar.task.freespace`) against a :class:`~trocar.sim.collision.CollisionChecker` with the
instruments at those poses, the hand open and, while held, the instrument attached at
``X_EI``. The dense re-check of each timed path runs at :data:`DRY_RUN_RECHECK_STEP_M` instead of
the physics run's 1 mm (measured on rp3b, 2 cores: the dry run takes 1.6 s with 1 mm and 0.57 s
with 5 mm, the kernels' 0.2 s warm-up included). With the planner's re-check floor of half the
10 mm clearance, a path that passes is still proven collision-free (clearance >= 5 mm - 5 mm = 0),
though not with the 4 mm margin of the physics run's re-check.

Planned durations are those of the trajectories the physics run follows (moves, settling and
dwells); the force-controlled closing of the hand, which ends when the finger forces settle, is
not in the pick's. The first phase that fails makes the rest ``skipped``; a failure is a result
(``success`` False, the planner's reason), never an exception.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose
from trocar.kinematics import fk, manipulability, warm_up
from trocar.planning.freespace import FreeSpaceOptions
from trocar.planning.grasp import plan_place, plan_top_down_grasp
from trocar.planning.pivot_task import TaskPlan, phase_segments
from trocar.planning.trajectory import Segment, joint_move
from trocar.robots import bh282, iiwa14, scene
from trocar.scenario import Scenario
from trocar.scenario.table import instrument_poses
from trocar.sim.collision import CollisionChecker
from trocar.sim.grasp import MOVE_SETTLE_S, GraspOptions
from trocar.task.dry_result import ROWS, DryRunResult, Rows, RowStatus
from trocar.task.freespace import CHECK_DISTANCE_M, FreeMove, plan_free_move
from trocar.task.phases.home import HOME_SETTLE_S
from trocar.task.phases.pick import PICK_SETTLE_S, PICK_SPEED_FRACTION
from trocar.task.phases.place import RELEASE_HEIGHT, RELEASE_S
from trocar.task.phases.transport import TRANSPORT_SETTLE_S
from trocar.task.plans import ROLL_OFFSETS, plan_task, planner_facts
from trocar.task.rundir import plain

#: Step of the dry run's re-check of every free-space path [m] (see the module docstring).
DRY_RUN_RECHECK_STEP_M = 0.005


def table_poses(scenario: Scenario) -> dict[str, FloatArray]:
    """Every instrument's pose X_WI (4, 4) [m] as ``[table]`` puts it (the scene's without it)."""
    table = scenario.table
    if table.instruments or table.jitter_xy > 0.0 or table.jitter_yaw_deg > 0.0:
        return instrument_poses(table, scenario.seed)
    return {name: np.asarray(X) for name, X in zip(scene.INSTRUMENT_NAMES, scene.X_WI, strict=True)}


def _checker(
    scenario_clearance: float,
    poses: dict[str, FloatArray],
    held: tuple[str, FloatArray] | None = None,
) -> CollisionChecker:
    """The scene at rest: instruments at ``poses``, hand open, ``held`` (name, X_EI) if given."""
    distmax = max(CHECK_DISTANCE_M, 2.0 * scenario_clearance)
    if held is None:
        return CollisionChecker(instrument_poses=poses, distmax=distmax)
    name, X_EI = held
    return CollisionChecker(held=name, X_EI=X_EI, instrument_poses=poses, distmax=distmax)


def _slow_move(q0: FloatArray, q1: FloatArray, fraction: float) -> float:
    """Duration [s] of a straight joint move at ``fraction`` of the joint speed limits."""
    speed = fraction * np.asarray(iiwa14.QD_MAX)
    return joint_move("move", q0, q1, joint_speed=speed, joint_acceleration=2.0 * speed).duration


def _task_rows(rows: Rows, plan: TaskPlan) -> None:
    """One row per planned sub-phase of the port task, with the duration of its segments."""
    segments = plan.trajectory.segments
    for phase, first, end in phase_segments(plan):
        status: RowStatus = "success" if phase.status == "success" else "failed"
        if phase.status == "skipped":
            status = "skipped"
        rows.add(
            phase.name,
            status,
            reason=phase.reason,
            planning_time_s=phase.planning_time_s,
            duration_s=sum(seg.duration for seg in segments[first:end]),
        )


def dry_run(scenario: Scenario, *, free_space: FreeSpaceOptions | None = None) -> DryRunResult:
    """Plan every phase of the physics task without simulating (see the module docstring).

    Args:
        scenario: The validated scenario.
        free_space: Settings of the free-space moves (budget, clearance, retries, ...); each
            move sets its seed, joint limits and lever on top, as in a physics run. Default
            :class:`~trocar.planning.freespace.FreeSpaceOptions` with the re-check step
            :data:`DRY_RUN_RECHECK_STEP_M`.

    Returns:
        The plan: ``success`` False with the failed row and the planner's reason when a phase
        cannot be planned (an unreachable port, grasp or place, no free-space path).
    """
    wall_start = time.perf_counter()
    base = free_space or FreeSpaceOptions(recheck_step_m=DRY_RUN_RECHECK_STEP_M)
    facts: dict[str, Any] = {"kernel_warmup_s": warm_up(), "free_space": {}}
    rows = Rows()
    _plan(scenario, base, rows, facts)
    finished = rows.finish()
    failed = rows.failed
    return DryRunResult(
        success=failed is None,
        reason="" if failed is None else str(failed["reason"]),
        failure_phase=None if failed is None else str(failed["name"]),
        rows=tuple(finished),
        planning_time_s=float(sum(r["planning_time_s"] for r in finished)),
        duration_s=float(sum(r["duration_s"] for r in finished)),
        wall_time_s=time.perf_counter() - wall_start,
        facts=plain(facts),
    )


def _plan(scenario: Scenario, base: FreeSpaceOptions, rows: Rows, facts: dict[str, Any]) -> None:
    """Plan the phases in order into ``rows`` and ``facts``; stop at the first failure."""
    clock = time.perf_counter
    home = np.asarray(scenario.motion.start_q, dtype=np.float64)
    target = scenario.pick.instrument
    poses = table_poses(scenario)
    X_WI = poses[target]
    X_WB = np.asarray(scene.X_WB)
    manipulability_facts: dict[str, float] = {}
    facts["manipulability"] = manipulability_facts
    manipulability_facts["home"] = float(manipulability(home))
    rows.add("home")

    start = clock()
    grasp = plan_top_down_grasp(X_WI, like=home)
    planning = clock() - start
    q_grasp = grasp.q[1] if grasp.success else None
    facts["pick"] = {"instrument": target, "X_WI": X_WI, "q_grasp": q_grasp}
    facts["grasp"] = {
        "success": grasp.success,
        "reason": grasp.reason,
        "psi_rad": grasp.psi,
        "gc": grasp.gc,
        "margin_rad": grasp.margin,
    }
    if not grasp.success:
        rows.add(
            "pick", "failed", reason=f"grasp planning: {grasp.reason}", planning_time_s=planning
        )
        return
    empty = _checker(base.clearance, poses)
    to_pregrasp = plan_free_move(
        scenario,
        base,
        "pick",
        home,
        grasp.q[0],
        empty,
        held=False,
        speed_fraction=PICK_SPEED_FRACTION,
    )
    done = _moved(rows, facts, "pick", to_pregrasp, "the pregrasp", planning)
    if done is None:
        return
    segment, planning = done
    g = GraspOptions()
    grasp_moves = sum(
        _slow_move(a, b, g.speed_fraction) + MOVE_SETTLE_S
        for a, b in ((grasp.q[0], grasp.q[1]), (grasp.q[1], grasp.q[2]))
    )
    duration = segment.duration + PICK_SETTLE_S + grasp_moves + g.hold_s
    rows.add("pick", planning_time_s=planning, duration_s=duration)

    X_EI = np.asarray(invert_pose(X_WB @ fk(grasp.q[1])) @ X_WI)
    facts["X_EI"] = X_EI
    lift = grasp.q[2]
    manipulability_facts["lift"] = float(manipulability(lift))
    start = clock()
    plan, roll, _ = plan_task(scenario, lift, X_WB, X_EI, ROLL_OFFSETS)
    planning = clock() - start
    facts["tip_roll_rad"] = roll
    if not plan.trajectory.segments:
        reason = f"the task cannot be planned with the nominal grasp: {plan.reason}"
        rows.add("transport", "failed", reason=reason, planning_time_s=planning)
        return
    held = _checker(base.clearance, poses, (target, X_EI))
    approach = plan.trajectory.segments[0].q_end
    manipulability_facts["approach_start"] = float(manipulability(approach))
    transport = plan_free_move(scenario, base, "transport", lift, approach, held, held=True)
    done = _moved(rows, facts, "transport", transport, "above the port", planning)
    if done is None:
        return
    segment, planning = done
    duration = segment.duration + TRANSPORT_SETTLE_S
    rows.add("transport", planning_time_s=planning, duration_s=duration)

    task, _, _ = plan_task(scenario, approach, X_WB, X_EI, (roll,))
    facts.update(planner_facts(task, scenario))
    _task_rows(rows, task)
    if not task.success or not task.trajectory.segments:
        return

    retracted = task.trajectory.segments[-1].q_end
    start = clock()
    place = plan_place(
        X_WI, invert_pose(bh282.X_EH) @ X_EI, release_height=RELEASE_HEIGHT, like=retracted
    )
    planning = clock() - start
    facts["place"] = {"success": place.success, "reason": place.reason, "margin_rad": place.margin}
    if not place.success:
        reason = f"place planning: {place.reason}"
        rows.add("place", "failed", reason=reason, planning_time_s=planning)
        return
    manipulability_facts["above_place"] = float(manipulability(place.q[0]))
    to_place = plan_free_move(scenario, base, "place", retracted, place.q[0], held, held=True)
    done = _moved(rows, facts, "place", to_place, "above the place", planning)
    if done is None:
        return
    segment, planning = done
    down_up = sum(
        _slow_move(a, b, PICK_SPEED_FRACTION)
        for a, b in ((place.q[0], place.q[1]), (place.q[1], place.q[2]))
    )
    duration = segment.duration + down_up + RELEASE_S
    rows.add("place", planning_time_s=planning, duration_s=duration)

    back = plan_free_move(scenario, base, "home", place.q[2], home, empty, held=False)
    done = _moved(rows, facts, "home", back, "home", 0.0)
    if done is None:
        return
    segment, planning = done
    rows.add("home", planning_time_s=planning, duration_s=segment.duration + HOME_SETTLE_S)


def _moved(
    rows: Rows, facts: dict[str, Any], phase: str, move: FreeMove, where: str, planning: float
) -> tuple[Segment, float] | None:
    """Record a planned free-space move of ``phase`` in ``facts``.

    Returns:
        Its segment and the phase's planning time with it added (``planning`` before), or None
        when it found no path (a failed row, with the planner's reason, is then added).
    """
    facts["free_space"][phase] = move.facts()
    planning += move.plan.planning_time_s
    if move.segment is None:
        reason = f"no path to {where}: {move.plan.reason}"
        rows.add(phase, "failed", reason=reason, planning_time_s=planning)
        return None
    return move.segment, planning


__all__ = ["DRY_RUN_RECHECK_STEP_M", "ROWS", "DryRunResult", "dry_run", "table_poses"]
