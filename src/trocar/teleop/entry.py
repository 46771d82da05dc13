"""The automatic part before the surgeon takes over: approach and insertion under the RCM loop.

:class:`Entry` is the task's port phase cut after its insertion: the tool is measured above the
port, the port task planned from there (as :class:`~trocar.task.phases.RcmTask` does), and only its
approach and insertion segments are tracked, with the abdominal wall and the RCM loop. It leaves
``ctx.X_EI``, ``ctx.setup`` and ``ctx.plan`` set for the teleoperation that follows, and keeps
its RCM loop (:attr:`Entry.loop`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from trocar.control.rcm_loop import RcmLoop, RcmLoopOptions
from trocar.geometry.arrays import BoolArray
from trocar.planning.trajectory import Trajectory
from trocar.sim.loop import TickLog
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.context import PhysicsContext
from trocar.task.motion import follow, measure_tool
from trocar.task.phase import loop_status, outcome
from trocar.task.plans import plan_task, planner_facts
from trocar.task.record import PhaseOutcome

#: The sub-phases the entry runs.
ENTRY_ROWS = ("approach", "insertion")


@dataclass(frozen=True)
class Entry:
    """Measure the tool, plan the port task and run its approach and insertion."""

    name: str = "entry"
    rows: tuple[str, ...] = ENTRY_ROWS
    #: The RCM loop the insertion ran (filled by :meth:`run`): the teleoperation goes on with
    #: it, its tool-in-hand estimate and its correction converged.
    loop: list[RcmLoop] = field(default_factory=list)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase (see the module docstring)."""
        world, scenario = ctx.world, ctx.scenario
        ctx.X_EI = measure_tool(world)
        start = time.perf_counter()
        plan, _, setup = plan_task(
            scenario, world.q, np.asarray(world.scene.X_WB), ctx.X_EI, (ctx.roll,)
        )
        planning = time.perf_counter() - start
        ctx.setup, ctx.plan = setup, plan
        facts = {"X_ET_measured": setup.X_ET, **planner_facts(plan, scenario)}
        segments = [s for s in plan.trajectory.segments if s.phase in ENTRY_ROWS]
        if {s.phase for s in segments} != set(ENTRY_ROWS):
            return outcome(
                self.name,
                status="failed",
                reason=plan.reason or "the port task has no approach and insertion",
                planning_time_s=planning,
                facts=facts,
            )
        trajectory = Trajectory(segments)
        sampled = trajectory.sample(CONTROL_PERIOD)
        self.loop.clear()
        self.loop.append(
            RcmLoop(
                X_WB=setup.X_WB, X_ET=setup.X_ET, fulcrum=setup.X_WF[:3, 3],
                options=RcmLoopOptions(enabled=ctx.options.rcm_loop),
            )
        )  # fmt: skip
        result = follow(ctx, trajectory, setup=setup, rcm=True, sampled=sampled, loop=self.loop[0])
        status, reason = loop_status(result)
        labels = np.asarray(result.log["phase"])
        parts = tuple(
            outcome(
                row,
                _rows(result.log, labels == row),
                status=status if status != "success" and row == labels[-1] else "success",
                reason=reason if row == labels[-1] else "",
            )
            for row in ENTRY_ROWS
            if (labels == row).any()
        )
        return outcome(
            self.name,
            result.log,
            status=status,
            reason=reason,
            planning_time_s=planning,
            facts=facts,
            parts=parts,
        )


def _rows(log: TickLog, mask: BoolArray) -> TickLog:
    """The rows of ``log`` where ``mask`` is set."""
    return TickLog(arrays={key: value[mask] for key, value in log.arrays.items()})


__all__ = ["ENTRY_ROWS", "Entry"]
