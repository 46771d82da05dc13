"""The pick: to the pregrasp above the instrument, then the grasp (descend, close, check, lift).

The grasp is planned from the instrument's pose as the tracker gives it (plus the options' error
and seeded jitter), with :func:`~trocar.planning.grasp.plan_top_down_grasp`; a collision-free move
(:func:`~trocar.task.freespace.plan_move`) at :data:`PICK_SPEED_FRACTION` of the joint speed
limits takes the open hand to the pregrasp, where
:func:`~trocar.sim.grasp.execute_grasp` descends, closes the fingers under tactile force control,
checks force closure and lifts. Every tick of the phase is logged as ``pick``; the grasp's own
sub-phases (descend, close, lift, hold) stay in its result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from trocar.planning.grasp import plan_top_down_grasp
from trocar.planning.trajectory import still
from trocar.sim.grasp import GraspResult, execute_grasp
from trocar.sim.loop import TickLog
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.motion import measure_tool
from trocar.task.phase import outcome
from trocar.task.record import PhaseOutcome, PhaseStatus

#: Fraction of the joint speed limits of the short moves near the table (pick, place).
PICK_SPEED_FRACTION = 0.2
#: Settling time appended to the move from home to the pregrasp [s].
PICK_SETTLE_S = 0.3


@dataclass(frozen=True)
class Pick:
    """Plan the grasp, move to the pregrasp and run the grasp; sets ``ctx.grasp``, ``ctx.X_EI``."""

    name: str = "pick"
    rows: tuple[str, ...] = ("pick",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase (see the module docstring)."""
        world, o = ctx.world, ctx.options
        X_WI = world.tracker_pose(world.scene.instrument_name)
        X_WI[:3, 3] += np.asarray(o.grasp_pose_error)
        facts: dict[str, Any] = {}
        if o.grasp_jitter_m > 0.0:
            jitter = np.random.default_rng(ctx.scenario.seed).normal(0.0, o.grasp_jitter_m, 2)
            X_WI[:2, 3] += jitter
            facts["grasp_jitter_offset_m"] = [float(v) for v in jitter]
        start = time.perf_counter()
        plan = plan_top_down_grasp(X_WI, like=world.q)
        planning = time.perf_counter() - start
        if not plan.success:
            reason = f"grasp planning: {plan.reason}"
            facts["grasp"] = {"success": False, "reason": reason, "epsilon": 0.0}
            return outcome(
                self.name,
                status="failed",
                reason=reason,
                planning_time_s=planning,
                facts=facts,
            )
        went = go_to(
            ctx,
            self.name,
            plan.q[0],
            held=False,
            where="the pregrasp",
            then=[still(self.name, plan.q[0], PICK_SETTLE_S)],
            speed_fraction=PICK_SPEED_FRACTION,
            payload=False,
        )
        facts["free_space"] = {self.name: went.move.facts()}
        planning += went.move.plan.planning_time_s
        if not went.ok:
            return outcome(
                self.name,
                went.log,
                status=went.status,
                reason=went.reason,
                planning_time_s=planning,
                facts=facts,
            )
        grasp = execute_grasp(world, plan, name=world.scene.instrument_name, monitors=o.monitors)
        facts["grasp"] = grasp_facts(grasp)
        log = went.log + relabelled(grasp.log, self.name)
        ctx.grasp = grasp
        if grasp.success:
            ctx.X_EI = measure_tool(world)
            return outcome(self.name, log, planning_time_s=planning, facts=facts)
        status: PhaseStatus = "aborted" if grasp.stop is not None else "failed"
        return outcome(
            self.name,
            log,
            status=status,
            reason=f"grasp failed: {grasp.reason}",
            planning_time_s=planning,
            facts=facts,
        )


def grasp_facts(grasp: GraspResult) -> dict[str, Any]:
    """The grasp's block of the summary."""
    return {
        "success": grasp.success,
        "reason": grasp.reason,
        "epsilon": grasp.epsilon,
        "force_closure": grasp.force_closure,
        "finger_forces_n": grasp.finger_forces,
        "contacts": int(grasp.contacts.positions.shape[0]),
        "slip_max_m": grasp.slip_max_m,
        "slip_max_rad": grasp.slip_max_rad,
        "lifted_height_m": grasp.lifted_height_m,
        "duration_s": float(grasp.t[-1] - grasp.t[0]) if grasp.t.size else 0.0,
        "mujoco_warnings": grasp.mujoco_warnings,
        "tactile_n": [float(v) for v in grasp.tactile],
    }


def relabelled(log: TickLog, phase: str) -> TickLog:
    """``log`` with every tick labelled ``phase``."""
    arrays = dict(log.arrays)
    arrays["phase"] = np.full(log.n, phase, dtype=f"<U{len(phase)}")
    return replace(log, arrays=arrays)
