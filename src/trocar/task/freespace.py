"""Free-space moves of the physics task: OMPL plans checked against the scene as it is now.

Every move of the arm outside the port and away from the table top (home to the pregrasp, the
transport with the instrument, the move from the retraction to above the place, the way home) is
planned by :func:`~trocar.planning.freespace.plan_free` (RRTConnect, shortcutting, time-optimal
parameterisation under the joint speed and acceleration limits, a dense re-check) against a
:class:`~trocar.sim.collision.CollisionChecker` built for the moment of the move: the instruments
on the table where they lie now, the hand's joints as they are, and the held instrument (if any)
attached at the measured tool-in-hand transform. The short moves at the table (the grasp's
descent and lift, the place's descent and rise) stay straight joint moves: they end within the
clearance of the table or the instrument by design.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.planning.freespace import (
    ClearanceChecker,
    FreeSpaceOptions,
    FreeSpacePlan,
    plan_free,
)
from trocar.planning.trajectory import Segment, Trajectory, free_move
from trocar.robots import iiwa14, scene
from trocar.scenario import Scenario
from trocar.sim.collision import CollisionChecker
from trocar.sim.loop import TickLog, empty_log
from trocar.task.context import PhysicsContext
from trocar.task.motion import follow
from trocar.task.phase import loop_status
from trocar.task.plans import task_limits
from trocar.task.record import PhaseStatus

#: Distance from the flange of the farthest point the arm carries [m]: the open hand's
#: fingertips (about 0.25 m), or the held instrument's far end (its 0.565 m beside the 0.18 m
#: grasp offset) for the re-check's bound of the motion of any point.
LEVER_EMPTY_M, LEVER_HELD_M = 0.3, 0.75
#: Largest distance the checker resolves [m] (at least twice the planner's clearance): a move's
#: reported ``min_clearance_m`` of 0.05 means that nothing came within 50 mm.
CHECK_DISTANCE_M = 0.05
#: Seed offsets of the moves of one run (the scenario's seed plus these), so that each move's
#: plan is reproducible and the moves do not share one random stream.
MOVE_SEEDS = {"pick": 0, "transport": 1000, "place": 2000, "home": 3000}


@dataclass(frozen=True)
class FreeMove:
    """A planned free-space move: the segment to follow (None on failure) and the planner's result.

    Attributes:
        segment: The timed segment from the arm's configuration to the goal (None on failure).
        plan: The planner's result (reason, planning time, clearance, tries).
    """

    segment: Segment | None
    plan: FreeSpacePlan

    def facts(self) -> dict[str, Any]:
        """The move's block of a phase's facts."""
        p = self.plan
        return {
            "planner": p.planner,
            "success": p.success,
            "reason": p.reason,
            "planning_time_s": p.planning_time_s,
            "tries": p.tries,
            "direct": p.direct,
            "min_clearance_m": p.min_clearance_m,
            "path_length_rad": p.path_length_rad,
            "straight_length_rad": p.straight_length_rad,
            "duration_s": None if self.segment is None else self.segment.duration,
            "recheck_states": p.checks,
        }


def checker_now(ctx: PhysicsContext, *, held: bool, distmax: float = 0.05) -> CollisionChecker:
    """A collision checker of the scene as the world is now (instruments, hand, held tool).

    Args:
        ctx: The run's context (its world and measured ``X_EI``).
        held: Whether the hand holds the instrument (it is then part of the robot).
        distmax: Distances beyond this are not resolved [m] (the clearance reported is at most
            this).
    """
    world = ctx.world
    poses = {
        name: world.body_pose(name)
        for name in scene.INSTRUMENT_NAMES
        if not (held and name == world.scene.instrument_name)
    }
    return CollisionChecker(
        held=world.scene.instrument_name if held else None,
        X_EI=ctx.X_EI if held else None,
        instrument_poses=poses,
        hand_qpos=world.hand_qpos,
        distmax=distmax,
    )


def plan_move(
    ctx: PhysicsContext,
    phase: str,
    goal: FloatArray,
    *,
    held: bool,
    speed_fraction: float | None = None,
) -> FreeMove:
    """Plan a free-space move of ``phase`` from the arm's configuration to ``goal``.

    Args:
        ctx: The run's context.
        phase: The phase the move belongs to (its segment's phase, and the seed's offset).
        goal: Goal configuration (7,) [rad].
        held: Whether the hand holds the instrument (it is then part of the robot).
        speed_fraction: Joint speed limit as a fraction of the data sheet's, with twice that as
            the acceleration limit [1/s]; default the scenario's joint speeds and acceleration.

    Returns:
        The move; ``segment`` None when the planner found no path (its reason says why).
    """
    base = ctx.options.free_space
    checker = checker_now(ctx, held=held, distmax=max(CHECK_DISTANCE_M, 2.0 * base.clearance))
    return plan_free_move(
        ctx.scenario,
        base,
        phase,
        ctx.world.q,
        goal,
        checker,
        held=held,
        speed_fraction=speed_fraction,
    )


def plan_free_move(
    scenario: Scenario,
    base: FreeSpaceOptions,
    phase: str,
    start: FloatArray,
    goal: FloatArray,
    checker: ClearanceChecker,
    *,
    held: bool,
    speed_fraction: float | None = None,
) -> FreeMove:
    """A free-space move of ``phase`` with the options every move of the task uses.

    On top of ``base``: the seed ``scenario.seed`` plus :data:`MOVE_SEEDS` of the phase, the
    scenario's joint speed and acceleration limits (or ``speed_fraction`` of the data sheet's
    speeds, twice that as accelerations), and the lever of the open or the holding hand.

    Args:
        scenario: The scenario (seed, joint limits).
        base: The free-space settings.
        phase: The phase the move belongs to.
        start: Start configuration (7,) [rad].
        goal: Goal configuration (7,) [rad].
        checker: The collision checker of the scene at that moment.
        held: Whether the hand holds the instrument.
        speed_fraction: See above; default the scenario's limits.
    """
    limits = task_limits(scenario)
    speed, acceleration = limits.joint_speed, limits.joint_acceleration
    if speed_fraction is not None:
        speed = speed_fraction * np.asarray(iiwa14.QD_MAX)
        acceleration = 2.0 * speed
    options = replace(
        base,
        seed=scenario.seed + MOVE_SEEDS.get(phase, 0),
        joint_speed=speed,
        joint_acceleration=acceleration,
        lever_m=LEVER_HELD_M if held else LEVER_EMPTY_M,
    )
    plan = plan_free(start, goal, checker, options=options)
    if not plan.success or plan.trajectory is None:
        return FreeMove(segment=None, plan=plan)
    segment = free_move(phase, plan.trajectory, planning_time_s=plan.planning_time_s)
    return FreeMove(segment=segment, plan=plan)


@dataclass(frozen=True)
class Went:
    """A free-space move planned and followed (or not: no path, or a monitor's stop).

    Attributes:
        move: The planned move.
        status: ``success``, ``failed`` (no path) or the loop's stop (``aborted``, ``failed``).
        reason: Why not ("" on success).
        log: The ticks that ran (empty when there was no path).
    """

    move: FreeMove
    status: PhaseStatus
    reason: str
    log: TickLog

    @property
    def ok(self) -> bool:
        """Whether the move was planned and followed to its end."""
        return self.status == "success"


def go_to(
    ctx: PhysicsContext,
    phase: str,
    goal: FloatArray,
    *,
    held: bool,
    where: str,
    then: Sequence[Segment] = (),
    speed_fraction: float | None = None,
    payload: bool = True,
) -> Went:
    """Plan a free-space move to ``goal`` (:func:`plan_move`), then follow it and ``then``.

    Args:
        ctx: The run's context.
        phase: The phase the move belongs to.
        goal: Goal configuration (7,) [rad].
        held: Whether the hand holds the instrument.
        where: What the goal is, for the reason of a failure ("the pregrasp": "no path to the
            pregrasp: ...").
        then: Segments followed after the move (a settling still, a straight descent).
        speed_fraction: See :func:`plan_move`.
        payload: Whether the controller's model carries the instrument at ``ctx.X_EI``.
    """
    move = plan_move(ctx, phase, goal, held=held, speed_fraction=speed_fraction)
    if move.segment is None:
        return Went(move, "failed", f"no path to {where}: {move.plan.reason}", empty_log())
    result = follow(ctx, Trajectory([move.segment, *then]), payload=payload, setup=ctx.setup)
    status, reason = loop_status(result)
    return Went(move, status, reason, result.log)


__all__ = ["FreeMove", "Went", "checker_now", "go_to", "plan_free_move", "plan_move"]
