"""Dry run of the physics task: every phase planned as the physics run plans it, nothing simulated.

:func:`dry_run` plans, in the order of :func:`~trocar.task.physics.physics_phases` and without a
:class:`~trocar.sim.world.World`:

- **pick**: the top-down grasp of :data:`~trocar.task.context.INSTRUMENT` from its scene pose
  ``X_WI`` (:data:`trocar.robots.scene.X_WI`, no tracker error) on the elbow side of the start pose,
  and the free-space move home -> pregrasp at :data:`~trocar.task.phases.pick.PICK_SPEED_FRACTION`
  of the joint speed limits;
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
instruments at their scene poses, the hand open and, while held, the instrument attached at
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
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose
from trocar.kinematics import fk, manipulability, warm_up
from trocar.planning.freespace import FreeSpaceOptions, plan_free
from trocar.planning.grasp import plan_place, plan_top_down_grasp
from trocar.planning.pivot_task import TaskPlan
from trocar.planning.trajectory import free_move, joint_move
from trocar.robots import bh282, iiwa14, scene
from trocar.scenario import Scenario
from trocar.sim.collision import CollisionChecker
from trocar.sim.grasp import MOVE_SETTLE_S, GraspOptions
from trocar.task.context import INSTRUMENT
from trocar.task.freespace import (
    CHECK_DISTANCE_M,
    LEVER_EMPTY_M,
    LEVER_HELD_M,
    MOVE_SEEDS,
    FreeMove,
)
from trocar.task.phases.home import HOME_SETTLE_S
from trocar.task.phases.pick import PICK_SETTLE_S, PICK_SPEED_FRACTION
from trocar.task.phases.place import RELEASE_HEIGHT, RELEASE_S
from trocar.task.phases.transport import TRANSPORT_SETTLE_S
from trocar.task.plans import ROLL_OFFSETS, plan_task, planner_facts, task_limits

#: Step of the dry run's re-check of every free-space path [m] (see the module docstring).
DRY_RUN_RECHECK_STEP_M = 0.005
#: The rows of a dry run, in order: the rows of a physics run's summary.
ROWS = (
    "home",
    "pick",
    "transport",
    "approach",
    "insertion",
    "pivot",
    "still",
    "pivot_reverse",
    "still",
    "retraction",
    "place",
    "home",
)

RowStatus = Literal["success", "failed", "skipped"]


@dataclass(frozen=True)
class DryRunResult:
    """The planned task: one row per phase of the physics run, and what the planners found.

    Attributes:
        success: Whether every phase planned.
        reason: Why not: the failed phase's reason ("" on success).
        failure_phase: The name of the row that failed (None on success).
        rows: One per row of :data:`ROWS`, read-only mappings with ``name``, ``status``
            (``success``, ``failed`` or ``skipped``), ``planning_time_s`` [s], ``duration_s``
            (the planned duration [s]; 0 for a row not planned) and ``reason`` ("" on success).
        planning_time_s: Total planning time of the rows [s] (the free-space re-checks not
            included, as in a physics run's summary).
        duration_s: Total planned duration [s] (the hand's closing not included).
        wall_time_s: Wall time of :func:`dry_run` [s], the kernels' warm-up included.
        facts: What the planners found, JSON-ready (read-only): ``grasp`` (arm angle, elbow
            configuration, joint-limit margin), ``X_EI`` (the nominal tool-in-hand transform),
            ``tip_roll_rad`` (the roll chosen), ``planner`` (the pivot's gc, arm angles and
            objective), ``place``, ``free_space`` (one block per move), ``manipulability``
            (at home, the lift, the approach start and above the place) and
            ``kernel_warmup_s``.
    """

    success: bool
    reason: str
    failure_phase: str | None
    rows: tuple[Mapping[str, Any], ...]
    planning_time_s: float
    duration_s: float
    wall_time_s: float
    facts: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Freeze the rows and the facts."""
        object.__setattr__(self, "rows", tuple(MappingProxyType(dict(r)) for r in self.rows))
        object.__setattr__(self, "facts", MappingProxyType(dict(self.facts)))

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-ready values (``rows`` a list of dicts)."""
        return {
            "success": self.success,
            "reason": self.reason,
            "failure_phase": self.failure_phase,
            "rows": [dict(r) for r in self.rows],
            "planning_time_s": self.planning_time_s,
            "duration_s": self.duration_s,
            "wall_time_s": self.wall_time_s,
            "facts": _plain(dict(self.facts)),
        }


class _Rows:
    """The rows planned so far; the first failure ends the plan and skips the rest."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.failed: dict[str, Any] | None = None

    def add(
        self,
        name: str,
        status: RowStatus = "success",
        *,
        reason: str = "",
        planning_time_s: float = 0.0,
        duration_s: float = 0.0,
    ) -> bool:
        """Add a row; False once a row failed."""
        row = {
            "name": name,
            "status": status,
            "planning_time_s": float(planning_time_s),
            "duration_s": float(duration_s),
            "reason": reason,
        }
        self.rows.append(row)
        if status == "failed" and self.failed is None:
            self.failed = row
        return self.failed is None

    def finish(self) -> list[dict[str, Any]]:
        """All rows of :data:`ROWS`: the ones after the failure skipped, with its reason."""
        if self.failed is not None:
            why = f"not run: {self.failed['name']} failed: {self.failed['reason']}"
            for row in self.rows[self.rows.index(self.failed) + 1 :]:
                row.update(status="skipped", duration_s=0.0, reason=why)
            for name in ROWS[len(self.rows) :]:
                self.add(name, "skipped", reason=why)
        return self.rows


def _checker(scenario_clearance: float, X_EI: FloatArray | None) -> CollisionChecker:
    """The scene at rest: instruments at their scene poses, hand open, ``X_EI`` held if given."""
    distmax = max(CHECK_DISTANCE_M, 2.0 * scenario_clearance)
    if X_EI is None:
        return CollisionChecker(distmax=distmax)
    return CollisionChecker(held=INSTRUMENT, X_EI=X_EI, distmax=distmax)


def _move(
    scenario: Scenario,
    base: FreeSpaceOptions,
    phase: str,
    start: FloatArray,
    goal: FloatArray,
    checker: CollisionChecker,
    *,
    held: bool,
    speed_fraction: float | None = None,
) -> FreeMove:
    """A free-space move planned with the options of the physics run's move of ``phase``."""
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


def _slow_move(q0: FloatArray, q1: FloatArray, fraction: float) -> float:
    """Duration [s] of a straight joint move at ``fraction`` of the joint speed limits."""
    speed = fraction * np.asarray(iiwa14.QD_MAX)
    return joint_move("move", q0, q1, joint_speed=speed, joint_acceleration=2.0 * speed).duration


def _task_rows(rows: _Rows, plan: TaskPlan) -> None:
    """One row per planned sub-phase of the port task, with the duration of its segments."""
    segments = plan.trajectory.segments
    k = 0
    for phase in plan.phases:
        first = k
        while k < len(segments) and segments[k].phase == phase.name:
            k += 1
            if phase.name == "still":
                break
        status: RowStatus = "success" if phase.status == "success" else "failed"
        if phase.status == "skipped":
            status = "skipped"
        duration = sum(s.duration for s in segments[first:k])
        rows.add(
            phase.name,
            status,
            reason=phase.reason,
            planning_time_s=phase.planning_time_s,
            duration_s=duration,
        )


def _plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars and read-only mappings as plain Python values."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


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
    rows = _Rows()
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
        facts=_plain(facts),
    )


def _plan(scenario: Scenario, base: FreeSpaceOptions, rows: _Rows, facts: dict[str, Any]) -> None:
    """Plan the phases in order into ``rows`` and ``facts``; stop at the first failure."""
    clock = time.perf_counter
    home = np.asarray(scenario.motion.start_q, dtype=np.float64)
    X_WI = np.asarray(scene.X_WI[scene.INSTRUMENT_NAMES.index(INSTRUMENT)])
    X_WB = np.asarray(scene.X_WB)
    manipulability_facts: dict[str, float] = {}
    facts["manipulability"] = manipulability_facts
    manipulability_facts["home"] = float(manipulability(home))
    rows.add("home")

    start = clock()
    grasp = plan_top_down_grasp(X_WI, like=home)
    planning = clock() - start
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
    empty = _checker(base.clearance, None)
    to_pregrasp = _move(
        scenario,
        base,
        "pick",
        home,
        grasp.q[0],
        empty,
        held=False,
        speed_fraction=PICK_SPEED_FRACTION,
    )
    facts["free_space"]["pick"] = to_pregrasp.facts()
    planning += to_pregrasp.plan.planning_time_s
    if to_pregrasp.segment is None:
        reason = f"no path to the pregrasp: {to_pregrasp.plan.reason}"
        rows.add("pick", "failed", reason=reason, planning_time_s=planning)
        return
    g = GraspOptions()
    grasp_moves = sum(
        _slow_move(a, b, g.speed_fraction) + MOVE_SETTLE_S
        for a, b in ((grasp.q[0], grasp.q[1]), (grasp.q[1], grasp.q[2]))
    )
    duration = to_pregrasp.segment.duration + PICK_SETTLE_S + grasp_moves + g.hold_s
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
    held = _checker(base.clearance, X_EI)
    approach = plan.trajectory.segments[0].q_end
    manipulability_facts["approach_start"] = float(manipulability(approach))
    transport = _move(scenario, base, "transport", lift, approach, held, held=True)
    facts["free_space"]["transport"] = transport.facts()
    planning += transport.plan.planning_time_s
    if transport.segment is None:
        reason = f"no path to above the port: {transport.plan.reason}"
        rows.add("transport", "failed", reason=reason, planning_time_s=planning)
        return
    duration = transport.segment.duration + TRANSPORT_SETTLE_S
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
    to_place = _move(scenario, base, "place", retracted, place.q[0], held, held=True)
    facts["free_space"]["place"] = to_place.facts()
    planning += to_place.plan.planning_time_s
    if to_place.segment is None:
        reason = f"no path to above the place: {to_place.plan.reason}"
        rows.add("place", "failed", reason=reason, planning_time_s=planning)
        return
    down_up = sum(
        _slow_move(a, b, PICK_SPEED_FRACTION)
        for a, b in ((place.q[0], place.q[1]), (place.q[1], place.q[2]))
    )
    duration = to_place.segment.duration + down_up + RELEASE_S
    rows.add("place", planning_time_s=planning, duration_s=duration)

    back = _move(scenario, base, "home", place.q[2], home, empty, held=False)
    facts["free_space"]["home"] = back.facts()
    if back.segment is None:
        reason = f"no path to home: {back.plan.reason}"
        rows.add("home", "failed", reason=reason, planning_time_s=back.plan.planning_time_s)
        return
    duration = back.segment.duration + HOME_SETTLE_S
    rows.add("home", planning_time_s=back.plan.planning_time_s, duration_s=duration)


__all__ = ["DRY_RUN_RECHECK_STEP_M", "ROWS", "DryRunResult", "dry_run"]
