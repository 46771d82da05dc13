"""The place: the instrument put back where it was picked, planned from the grasp as measured now.

:func:`~trocar.planning.grasp.plan_place` plans the palm above the spot, at
:data:`RELEASE_HEIGHT` above it and above again after the release, from the instrument's pose in
the palm measured after the retraction (so the slip gathered on the way counts). A collision-free
move (:func:`~trocar.task.freespace.plan_move`) at the scenario's joint speeds takes the instrument
above the spot, a slow straight joint move down to the release;
the hand opens over :data:`RELEASE_OPEN_S` (slip is no longer sensed from there: the hand holds
nothing) and, after :data:`RELEASE_S` in all, rises. The put-down instrument's pose against the
one it was picked from is the place error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from trocar.geometry.se3 import invert_pose
from trocar.geometry.so3 import rotation_distance
from trocar.planning.grasp import plan_place
from trocar.planning.trajectory import Segment, Trajectory, joint_move, still
from trocar.robots import bh282, iiwa14
from trocar.sim.grasp import hand_instrument_contacts
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.motion import follow, measure_tool
from trocar.task.phase import loop_status, outcome
from trocar.task.phases.pick import PICK_SPEED_FRACTION
from trocar.task.record import PhaseOutcome

#: Height above its resting pose at which the instrument is let go [m].
RELEASE_HEIGHT = 0.002
#: Time the hand takes to open at the release, and the time it is given in all [s].
RELEASE_OPEN_S, RELEASE_S = 0.3, 0.6
#: Largest distance of the put-down instrument from where it was picked still counted a place [m].
PLACE_TOLERANCE_M = 0.005


@dataclass(frozen=True)
class Place:
    """Put the instrument back at ``ctx.X_WI_rest`` (see the module docstring)."""

    name: str = "place"
    rows: tuple[str, ...] = ("place",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase; its facts hold the ``place`` block of the summary."""
        world = ctx.world
        ctx.X_EI = measure_tool(world)
        start = time.perf_counter()
        place = plan_place(
            ctx.X_WI_rest,
            invert_pose(bh282.X_EH) @ ctx.X_EI,
            release_height=RELEASE_HEIGHT,
            like=world.q,
        )
        planning = time.perf_counter() - start
        facts: dict[str, Any] = {
            "success": False,
            "reason": place.reason,
            "margin_rad": place.margin,
        }
        if not place.success:
            reason = f"place planning: {place.reason}"
            return outcome(
                self.name,
                status="failed",
                reason=reason,
                planning_time_s=planning,
                facts={"place": facts},
            )
        slow = PICK_SPEED_FRACTION * np.asarray(iiwa14.QD_MAX)

        def move(a: np.ndarray, b: np.ndarray) -> Segment:
            return joint_move(self.name, a, b, joint_speed=slow, joint_acceleration=2.0 * slow)

        went = go_to(
            ctx,
            self.name,
            place.q[0],
            held=True,
            where="above the place",
            then=[move(place.q[0], place.q[1])],
        )
        planning += went.move.plan.planning_time_s
        free = {"free_space": {self.name: went.move.facts()}}
        status, reason, log = went.status, went.reason, went.log
        if status == "success":
            world.hold(None)
            up = Trajectory([still(self.name, place.q[1], RELEASE_S), move(place.q[1], place.q[2])])
            t = up.sample(CONTROL_PERIOD).t
            opening = np.clip(t / RELEASE_OPEN_S, 0.0, 1.0)[:, None]
            hand = (1.0 - opening) * world.hand_targets[None, :]
            released = follow(ctx, up, payload=False, setup=ctx.setup, hand=hand)
            status, reason = loop_status(released)
            log = log + released.log
        if status != "success":
            return outcome(
                self.name,
                log,
                status=status,
                reason=reason,
                planning_time_s=planning,
                facts={"place": facts, **free},
            )
        X_WI = world.body_pose(world.scene.instrument_name)
        rest = ctx.X_WI_rest
        error = float(np.linalg.norm(X_WI[:3, 3] - rest[:3, 3]))
        contacts = int(
            hand_instrument_contacts(world, world.scene.instrument_name).positions.shape[0]
        )
        reason = ""
        if contacts:
            reason = f"the hand still touches the instrument after rising ({contacts} contacts)"
        elif error > PLACE_TOLERANCE_M:
            reason = (
                f"put down {1e3 * error:.1f} mm from where it was picked (> {PLACE_TOLERANCE_M} m)"
            )
        facts.update(
            success=not reason,
            reason=reason,
            release_height_m=RELEASE_HEIGHT,
            position_error_m=error,
            height_error_m=float(X_WI[2, 3] - rest[2, 3]),
            rotation_error_rad=float(rotation_distance(rest[:3, :3], X_WI[:3, :3])),
            hand_contacts_after_rise=contacts,
        )
        return outcome(
            self.name,
            log,
            status="failed" if reason else "success",
            reason=reason,
            planning_time_s=planning,
            facts={"place": facts, **free},
        )
