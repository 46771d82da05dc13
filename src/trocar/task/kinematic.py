"""Kinematic mode of the main job: the planned task played on the scene model, no dynamics.

Every phase of the port task (approach .. retraction) is planned with the scenario's own grasp
(``[instrument]``, fixed in the hand), sampled at 1 kHz and played on the MuJoCo scene
(:class:`~trocar.sim.kinematic.KinematicReplay`); the instrument's tip and axis come from the
scene, not from trocar's own kinematics. A failed plan still plays the phases before the failure.
"""

from __future__ import annotations

import time

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.planning.pivot_task import PHASES, plan_pivot_task
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.scenario import Scenario
from trocar.sim import KinematicReplay, SceneModel
from trocar.sim.loop import TickLog, empty_log
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.motion import planned_tips
from trocar.task.plans import part_outcomes, planner_facts, task_limits
from trocar.task.progress import Progress
from trocar.task.record import Failure, PhaseOutcome, RunRecord

#: What a kinematic run logs per tick.
FIELDS = ("t", "phase", "q", "qd", "tip", "axis", "flange", "R_WT", "tip_ref")


def run_kinematic(
    scenario: Scenario, *, fulcrum: FloatArray, progress: Progress | None = None
) -> RunRecord:
    """Plan and play the port task (see the module docstring); nothing is written here.

    Args:
        scenario: The validated scenario.
        fulcrum: The true trocar point (3,) [m] in W.
        progress: Told each sub-phase's end once the task has been played (no ticks).
    """
    wall_start = time.perf_counter()
    world = SceneModel()
    setup = PortSetup(X_WF=scenario.port.X_WF, X_WB=world.X_WB, X_ET=scenario.instrument.X_ET)
    motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
    start = np.asarray(scenario.motion.start_q)
    plan = plan_pivot_task(
        setup, motion, start, task_limits(scenario), scenario.planner.options(), keep_sides=True
    )
    planning = sum(p.planning_time_s for p in plan.phases)
    arrays: dict[str, np.ndarray] = {}
    parts: tuple[PhaseOutcome, ...] = tuple(
        PhaseOutcome(name=p.name, status=p.status, reason=p.reason) for p in plan.phases
    )
    if plan.trajectory.segments:
        sampled = plan.trajectory.sample(CONTROL_PERIOD)
        truth = KinematicReplay(world, setup.X_ET).replay(sampled.q)
        arrays = {
            "t": sampled.t,
            "phase": sampled.phase,
            "q": sampled.q,
            "qd": sampled.qd,
            "tip": truth.tip,
            "axis": truth.axis,
            "flange": truth.flange,
            "R_WT": truth.R_WT,
            "tip_ref": planned_tips(plan.trajectory, sampled, setup),
        }
        parts = part_outcomes(plan, sampled, TickLog(arrays=arrays))
    log = TickLog(arrays=arrays or {k: v for k, v in empty_log().arrays.items() if k in FIELDS})
    task = PhaseOutcome(
        name="rcm_task",
        status="success" if plan.success else "failed",
        reason=plan.reason,
        planning_time_s=planning,
        start_s=0.0 if log.n else None,
        duration_s=log.n * CONTROL_PERIOD,
        samples=log.n,
        parts=parts,
        log=log,
    )
    if progress is not None:
        for part in parts:
            progress.phase_ended(part)
    failure = None
    if not plan.success:
        failure = Failure(phase=plan.failure_phase or PHASES[0], reason=plan.reason)
    return RunRecord(
        scenario=scenario,
        mode="kinematic",
        status="success" if plan.success else "failed",
        failure=failure,
        phases=(task,),
        log=log,
        fulcrum=fulcrum,
        wall_time_s=time.perf_counter() - wall_start,
        facts=planner_facts(plan, scenario),
    )
