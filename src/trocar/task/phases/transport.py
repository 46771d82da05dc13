"""The transport: the task planned with the measured grasp, the instrument carried above the port.

The tool-in-hand transform measured after the grasp (``X_ET = (X_WB fk(q))^-1 X_WI T_I(roll)``,
``X_WI`` from the tracker, ``T_I`` the tip frame turned about the shaft by the first of
:data:`~trocar.task.plans.ROLL_OFFSETS` that plans) is what the port task is planned with; the
controller's payload is the instrument at its measured centre of mass; the abdominal wall is
attached to the world from here on; and a collision-free move with the instrument in the hand
(:func:`~trocar.task.freespace.plan_move`) takes the arm to the start of the plan (the approach
pose above the port), where it settles for :data:`TRANSPORT_SETTLE_S`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from trocar.planning.trajectory import still
from trocar.sim.wall import AbdominalWall
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.motion import measure_tool
from trocar.task.phase import outcome
from trocar.task.plans import ROLL_OFFSETS, plan_task
from trocar.task.record import PhaseOutcome

#: Settling time above the port before the tool is measured again [s].
TRANSPORT_SETTLE_S = 0.5


@dataclass(frozen=True)
class Transport:
    """Plan the task with the measured grasp and carry the instrument to above the port.

    Sets ``ctx.X_EI``, ``ctx.roll``, ``ctx.setup`` and ``ctx.plan``; attaches the wall.
    """

    name: str = "transport"
    rows: tuple[str, ...] = ("transport",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase (see the module docstring)."""
        world, scenario = ctx.world, ctx.scenario
        ctx.X_EI = measure_tool(world)
        start = time.perf_counter()
        plan, roll, setup = plan_task(
            scenario, world.q, np.asarray(world.scene.X_WB), ctx.X_EI, ROLL_OFFSETS, ctx.X_WF
        )
        planning = time.perf_counter() - start
        ctx.roll, ctx.setup, ctx.plan = roll, setup, plan
        facts: dict[str, Any] = {
            "X_ET_after_grasp": setup.X_ET,
            "X_ET_scenario": scenario.instrument.X_ET,
            "tip_roll_rad": roll,
        }
        if not plan.trajectory.segments:
            reason = f"the task cannot be planned with the measured grasp: {plan.reason}"
            return outcome(
                self.name,
                status="failed",
                reason=reason,
                planning_time_s=planning,
                facts=facts,
            )
        world.attach_wall(
            AbdominalWall(
                world.model,
                instrument=world.scene.instrument_name,
                X_WF=scenario.port.X_WF,
                stiffness=scenario.wall.stiffness,
            )
        )
        goal = plan.trajectory.segments[0].q_end
        went = go_to(
            ctx,
            self.name,
            goal,
            held=True,
            where="above the port",
            then=[still(self.name, goal, TRANSPORT_SETTLE_S)],
        )
        facts["free_space"] = {self.name: went.move.facts()}
        planning += went.move.plan.planning_time_s
        return outcome(
            self.name,
            went.log,
            status=went.status,
            reason=went.reason,
            planning_time_s=planning,
            note="collision-free move from the lift pose to above the port, then the tool is "
            "measured again and the task re-planned",
            facts=facts,
        )
