"""The task at the port, under the adaptive RCM loop (paper Fig. 9).

Above the port the hand has settled under the new direction of gravity: the tool is measured
again and the task (approach, insertion, pivot, still, pivot_reverse, still, retraction) re-planned
from there with the transport's roll (its approach is now a short correction move). It runs tick
by tick: computed torque on the joint plan, the hand holding its targets, the abdominal wall, and
in the samples of :data:`~trocar.results.metrics.RCM_PHASES` the RCM loop (100 Hz, tracker pose)
correcting the joint reference (unless the options switch it off). One summary row per planned
sub-phase.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from trocar.planning.pivot_task import PHASES
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.context import PhysicsContext
from trocar.task.motion import follow, measure_tool
from trocar.task.phase import loop_status, outcome
from trocar.task.plans import part_outcomes, plan_task, planner_facts
from trocar.task.record import PhaseOutcome


@dataclass(frozen=True)
class RcmTask:
    """Measure, re-plan and run the port task; sets ``ctx.X_EI``, ``ctx.setup``, ``ctx.plan``."""

    name: str = "rcm_task"
    rows: tuple[str, ...] = PHASES

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase (see the module docstring)."""
        world, scenario = ctx.world, ctx.scenario
        ctx.X_EI = measure_tool(world)
        start = time.perf_counter()
        plan, _, setup = plan_task(
            scenario, world.q, np.asarray(world.scene.X_WB), ctx.X_EI, (ctx.roll,), ctx.X_WF
        )
        planning = time.perf_counter() - start
        ctx.setup, ctx.plan = setup, plan
        facts = {"X_ET_measured": setup.X_ET, **planner_facts(plan, scenario)}
        if not plan.trajectory.segments:
            return outcome(
                self.name,
                status="failed",
                reason=plan.reason,
                planning_time_s=planning,
                facts=facts,
                parts=tuple(
                    PhaseOutcome(name=p.name, status=p.status, reason=p.reason) for p in plan.phases
                ),
            )
        sampled = plan.trajectory.sample(CONTROL_PERIOD)
        result = follow(ctx, plan.trajectory, setup=setup, rcm=True, sampled=sampled)
        status, reason = loop_status(result)
        stop = result.log.n if result.stop is not None else None
        parts = part_outcomes(
            plan, sampled, result.log, stopped_at=stop, status=status, reason=reason
        )
        failed = next((p for p in parts if not p.ok), None)
        return outcome(
            self.name,
            result.log,
            status="success" if failed is None else failed.status,
            reason="" if failed is None else failed.reason,
            planning_time_s=planning,
            facts=facts,
            parts=parts,
        )
