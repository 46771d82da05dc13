"""The task's plans: its limits, the port task for a measured tool, the rows of its sub-phases.

:func:`plan_task` plans the port task (approach, insertion, pivot, still, pivot_reverse, still,
retraction) with :func:`~trocar.planning.pivot_task.plan_pivot_task` from the arm's current
configuration, for the measured tool-in-hand transform turned by the first roll about the shaft
that plans in full.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.planning.pivot_task import TaskLimits, TaskPlan, phase_segments, plan_pivot_task
from trocar.planning.trajectory import SampledTrajectory
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.robots import iiwa14
from trocar.scenario import Scenario
from trocar.sim.loop import TickLog
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.motion import tip_frame
from trocar.task.record import PhaseOutcome, PhaseStatus

#: Rolls of the tip frame about the shaft (:func:`~trocar.task.motion.tip_frame`) tried in
#: order when the task is planned with the measured grasp [rad]: the first one the pivot planner
#: plans in full is used for the whole run. The measured grasp holds the tool 0.18 m beside the
#: flange axis (the scenario's nominal ``X_ET``: 0.095 m), so with the grasp's own roll (0) the
#: arm cannot reach the insertion start of ports F3 and F4.
ROLL_OFFSETS = tuple(float(a) for a in np.deg2rad([0, 90, -90, 180, 45, -45, 135, -135]))


def task_limits(scenario: Scenario) -> TaskLimits:
    """The scenario's motion limits as planner limits."""
    m = scenario.motion
    return TaskLimits(
        tip_speed=m.tip_speed,
        tip_acceleration=m.tip_acceleration,
        insertion_speed=m.insertion_speed,
        joint_speed=m.joint_speed_factor * iiwa14.QD_MAX,
        joint_acceleration=np.full(iiwa14.N_JOINTS, m.joint_acceleration),
        approach_height=m.approach_height,
        dwell=m.dwell,
    )


def plan_task(
    scenario: Scenario,
    q: FloatArray,
    X_WB: FloatArray,
    X_EI: FloatArray,
    rolls: tuple[float, ...],
    X_WF: FloatArray | None = None,
) -> tuple[TaskPlan, float, PortSetup]:
    """The task planned from ``q`` with the first roll of ``rolls`` that plans.

    The plan keeps the elbow side of ``q`` (``keep_sides`` of
    :func:`~trocar.planning.pivot_task.plan_pivot_task`): the arm gets there by a free-space move,
    which cannot pass the stretched elbow q4 = 0.

    Args:
        scenario: The scenario (port, path, limits, planner options).
        q: The arm's configuration the plan starts from (7,) [rad].
        X_WB: The robot base in W (4, 4).
        X_EI: The instrument body in the flange frame (4, 4), as measured.
        rolls: Rolls of the tip frame about the shaft to try, in order [rad].
        X_WF: The port frame to plan with (4, 4); default the scenario's ``port.X_WF``.

    Returns:
        ``(plan, roll, setup)``; when no roll plans, the first roll's (failed) plan.
    """
    motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
    first: tuple[TaskPlan, float, PortSetup] | None = None
    for roll in rolls:
        port = scenario.port.X_WF if X_WF is None else X_WF
        setup = PortSetup(X_WF=port, X_WB=X_WB, X_ET=X_EI @ tip_frame(roll))
        plan = plan_pivot_task(
            setup, motion, q, task_limits(scenario), scenario.planner.options(), keep_sides=True
        )
        if plan.success:
            return plan, roll, setup
        first = first or (plan, roll, setup)
    assert first is not None
    return first


def planner_facts(plan: TaskPlan, scenario: Scenario) -> dict[str, Any]:
    """The pivot planner's configuration and objective for the summary (empty without a pivot)."""
    pivot = plan.pivot
    if pivot is None or pivot.path is None:
        return {}
    return {
        "planner": {
            "gc": pivot.path.gc,
            "psi_mode": scenario.planner.psi_mode,
            "objective": pivot.objective,
            "rcm_check_max_m": pivot.rcm_check_max_m,
            "samples": int(pivot.path.s.size),
            "psi_range_rad": [float(pivot.path.psi.min()), float(pivot.path.psi.max())],
            "planning_time_s": pivot.planning_time_s,
        }
    }


def part_outcomes(
    plan: TaskPlan,
    sampled: SampledTrajectory,
    log: TickLog,
    *,
    stopped_at: int | None = None,
    status: PhaseStatus = "success",
    reason: str = "",
) -> tuple[PhaseOutcome, ...]:
    """One outcome per planned sub-phase of the task, from its segments and the ticks that ran.

    Each sub-phase owns the segments :func:`~trocar.planning.pivot_task.phase_segments` gives it.
    Row ``k`` of ``log`` is sample ``k`` of ``sampled``. The sub-phase in which the
    loop stopped (sample ``stopped_at``) gets ``status`` and ``reason``, and the ones after it are
    skipped; a sub-phase the planner could not plan keeps the planner's status and reason.
    """
    ran = log.n
    t = log["t"]
    last = sampled.t.size - 1
    stop_segment = -1 if stopped_at is None else int(sampled.segment[min(stopped_at, last)])
    parts: list[PhaseOutcome] = []
    stopped = False
    for phase, first, k in phase_segments(plan):
        ticks = np.flatnonzero(np.isin(sampled.segment[:ran], np.arange(first, k)))
        own: PhaseStatus = phase.status
        why = phase.reason
        if own == "success" and stopped:
            own, why = "skipped", f"not run: {reason}"
        elif own == "success" and first <= stop_segment < k:
            own, why, stopped = status, reason, True
        parts.append(
            PhaseOutcome(
                name=phase.name,
                status=own,
                reason=why,
                planning_time_s=phase.planning_time_s,
                start_s=float(t[ticks[0]]) if ticks.size else None,
                duration_s=ticks.size * CONTROL_PERIOD,
                samples=int(ticks.size),
            )
        )
    return tuple(parts)


__all__ = ["ROLL_OFFSETS", "part_outcomes", "plan_task", "planner_facts", "task_limits"]
