"""Registration of the trocar port by stereo (``[port] source = "vision"``), before the pick.

A collision-free move takes the open hand to the phantom scan pose
(:func:`trocar.planning.scan.phantom_scan`); its stereo pair is rendered and
:func:`trocar.perception.ports.estimate_ports` finds the openings' centres and outward axes. The
scenario's port (by name) becomes the port frame the task is planned with (``ctx.X_WF``): its
origin the estimated centre, its z the estimated axis, its x world x made perpendicular to z
(the scene's convention for the ports: an opening's rim is a circle, its turn about the axis is
not seen). The registration error against the true fulcrum site is in the ``port_registration``
facts. A port not seen fails the phase with reason ``not_detected``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.perception.ports import estimate_ports
from trocar.planning.scan import phantom_scan
from trocar.planning.trajectory import still
from trocar.sim.render import Renderer
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.phase import outcome
from trocar.task.phases.pick import PICK_SETTLE_S
from trocar.task.record import PhaseOutcome

#: Joint speed fraction of the move to the phantom scan pose.
SCAN_SPEED_FRACTION = 0.3


def port_frame(centre: FloatArray, axis: FloatArray) -> FloatArray:
    """A port frame (4, 4): origin ``centre`` [m], z ``axis``, x world x made perpendicular to z."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = centre
    return X


@dataclass(frozen=True)
class RegisterPort:
    """Estimate the scenario's port from the phantom scan; sets ``ctx.X_WF``."""

    name: str = "register_port"
    rows: tuple[str, ...] = ("register_port",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase (see the module docstring)."""
        world, port = ctx.world, ctx.scenario.port.name
        q = np.asarray(phantom_scan().q)
        went = go_to(
            ctx,
            self.name,
            q,
            held=False,
            where="the phantom scan pose",
            then=[still(self.name, q, PICK_SETTLE_S)],
            speed_fraction=SCAN_SPEED_FRACTION,
            payload=False,
        )
        log = went.log
        facts: dict[str, Any] = {"free_space": {self.name: went.move.facts()}}
        planning = went.move.plan.planning_time_s
        if not went.ok:
            return outcome(
                self.name,
                log,
                status=went.status,
                reason=went.reason,
                facts=facts,
                planning_time_s=planning,
            )
        data = world.data
        assert data is not None
        camera = ctx.scenario.camera
        with Renderer(world.model, camera.width, camera.height) as renderer:
            pair = renderer.stereo(data)
        seen = {
            e.name: e
            for e in estimate_ports(pair.left, pair.right, pair.left_camera, pair.right_camera)
        }
        true = world.scene.fulcrum_pose(port)
        block: dict[str, Any] = {"port": port, "seen": sorted(seen), "truth": _pose(true)}
        facts["port_registration"] = block
        if port not in seen:
            return outcome(
                self.name,
                log,
                status="failed",
                facts=facts,
                planning_time_s=planning,
                reason=f"not_detected: port {port} not seen from the phantom scan pose",
            )
        estimate = seen[port]
        ctx.X_WF = port_frame(estimate.centre_m, estimate.axis)
        cos = float(np.clip(ctx.X_WF[:3, 2] @ true[:3, 2], -1.0, 1.0))
        block.update(
            estimate=_pose(ctx.X_WF),
            errors={
                "position_m": float(np.linalg.norm(ctx.X_WF[:3, 3] - true[:3, 3])),
                "axis_rad": float(np.arccos(cos)),
            },
        )
        return outcome(self.name, log, facts=facts, planning_time_s=planning)


def _pose(X: FloatArray) -> dict[str, list[float]]:
    return {"centre_m": [float(v) for v in X[:3, 3]], "axis": [float(v) for v in X[:3, 2]]}


__all__ = ["RegisterPort", "port_frame"]
