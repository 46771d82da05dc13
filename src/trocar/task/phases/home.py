"""The first and the last phase: the arm at the scenario's start pose, and back there."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trocar.planning.trajectory import still
from trocar.sim.grasp import hand_instrument_contacts
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.phase import outcome
from trocar.task.record import PhaseOutcome

#: Settling time at home [s].
HOME_SETTLE_S = 0.3


@dataclass(frozen=True)
class StartAtHome:
    """The arm is reset at ``scenario.motion.start_q``: hand open, instruments at rest."""

    name: str = "home"
    rows: tuple[str, ...] = ("home",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Reset the world at the start pose (no tick runs)."""
        ctx.world.reset(np.asarray(ctx.scenario.motion.start_q, dtype=np.float64))
        return PhaseOutcome(name=self.name, status="success", start_s=0.0)


@dataclass(frozen=True)
class ReturnHome:
    """A collision-free move back to ``start_q`` at the scenario's joint speeds, then settling."""

    name: str = "home"
    rows: tuple[str, ...] = ("home",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Move home; report the hand's contacts with the instrument left there and its motion."""
        world = ctx.world
        home = np.asarray(ctx.scenario.motion.start_q, dtype=np.float64)
        X_WI0 = world.body_pose(world.scene.instrument_name)
        went = go_to(
            ctx,
            self.name,
            home,
            held=False,
            where="home",
            then=[still(self.name, home, HOME_SETTLE_S)],
            payload=False,
        )
        free = {"free_space": {self.name: went.move.facts()}}
        planning = went.move.plan.planning_time_s
        moved = float(
            np.linalg.norm(world.body_pose(world.scene.instrument_name)[:3, 3] - X_WI0[:3, 3])
        )
        contacts = int(
            hand_instrument_contacts(world, world.scene.instrument_name).positions.shape[0]
        )
        status, reason = went.status, went.reason
        if went.ok and contacts:
            status, reason = (
                "failed",
                f"the hand still touches the instrument ({contacts} contacts)",
            )
        facts = {"home": {"hand_contacts": contacts, "instrument_moved_m": moved}, **free}
        return outcome(
            self.name,
            went.log,
            status=status,
            reason=reason,
            planning_time_s=planning,
            facts=facts,
        )
