"""The pick on vision: scan, detect, servo to the pre-grasp view, estimate the pose, grasp.

1. **Scan.** A collision-free move takes the open hand to the table scan pose
   (:func:`trocar.planning.scan.table_scan`); its stereo pair is rendered and
   :func:`trocar.perception.perceive_pair` estimates every instrument's pose from the colour
   images. The scenario's ``[pick] instrument`` must be among them: not found -> ``not_detected``,
   found but not told apart by its handle code -> ``not_identified``.
2. **Approach.** The grasp is planned from that estimate
   (:func:`~trocar.planning.grasp.plan_top_down_grasp`) with its pregrasp raised by
   :data:`SERVO_VIEW_RISE_M`: the pre-grasp view, the servo's goal; a free move brings the hand
   :data:`APPROACH_RISE_M` above it, the servo's start.
3. **Servo.** IBVS (:class:`~trocar.task.servo.VisualServo`) on the handle's four corners, seen
   by the detector every frame with stereo depth (:class:`~trocar.task.vision.DetectorFeatures`),
   drives them to where they appear from the pre-grasp view
   (:func:`~trocar.task.vision.goal_corners`),
   within :data:`SERVO_TIMEOUT_S`; otherwise ``servo_not_converged``. The servo's frames are
   rendered at ``[camera] servo_scale`` of the full size (its tolerance stays in full-size
   pixels).
4. **Grasp.** The pose is estimated again in the pre-grasp view, near and top-down: the rigid fit
   (:func:`~trocar.task.vision.corner_pose`) of the handle's top face to its four corners
   triangulated from a full-size stereo pair rendered when the servo has converged; the grasp
   is planned from this estimate, a short move reaches its pregrasp and
   :func:`~trocar.sim.grasp.execute_grasp` descends, closes under tactile force control and
   lifts; the tool-in-hand transform is measured after it
   (:func:`~trocar.task.motion.measure_tool`).

Every tick is logged as ``pick``. The ``perception`` facts hold both estimates against the
simulator's pose, the servo's error against time, and the grasp's offset from the one planned on
the true pose; ``ctx.images`` gets the scan and last servo images with the overlays.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from trocar.control.ibvs import IbvsGains, IbvsLaw
from trocar.perception.pose import perceive_pair
from trocar.planning.grasp import plan_top_down_grasp
from trocar.planning.scan import table_scan
from trocar.planning.trajectory import still
from trocar.sim.grasp import execute_grasp
from trocar.sim.loop import TickLog, empty_log, run_loop
from trocar.sim.render import Renderer, StereoPair
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.camera_fault import CameraOutage, await_image, camera_outage
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.motion import arm_controller, measure_tool
from trocar.task.perception_facts import estimate_facts, grasp_offset, overlay, servo_facts
from trocar.task.phase import outcome
from trocar.task.phases.pick import PICK_SETTLE_S, PICK_SPEED_FRACTION, grasp_facts, relabelled
from trocar.task.phases.vision_settings import (
    APPROACH_RISE_M,
    SERVO_GAINS,
    SERVO_TIMEOUT_S,
    SERVO_VIEW_RISE_M,
    above,
    perception_reason,
    servo_size,
)
from trocar.task.record import PhaseOutcome, PhaseStatus
from trocar.task.servo import ServoMonitor, VisualServo
from trocar.task.vision import (
    DetectorFeatures,
    corner_pose,
    goal_camera,
    goal_corners,
    levelled,
    model_corners,
    shaft_of,
)


@dataclass(frozen=True)
class VisionPick:
    """Pick the scenario's instrument on vision (see the module docstring).

    Attributes:
        servo_timeout_s: Simulated time the servo may take [s].
        gains: The IBVS gains.
    """

    name: str = "pick"
    rows: tuple[str, ...] = ("pick",)
    servo_timeout_s: float = SERVO_TIMEOUT_S
    gains: IbvsGains = SERVO_GAINS

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        """Run the phase; sets ``ctx.grasp``, ``ctx.X_EI`` and ``ctx.images``."""
        world, camera = ctx.world, ctx.scenario.camera
        with Renderer(world.model, camera.width, camera.height) as renderer:
            w, h = servo_size(camera.width, camera.height, camera.servo_scale)
            if (w, h) == (camera.width, camera.height):
                return _Run(self, ctx, renderer, renderer).run()
            with Renderer(world.model, w, h) as small:
                return _Run(self, ctx, renderer, small).run()


@dataclass
class _Run:
    phase: VisionPick
    ctx: PhysicsContext
    renderer: Renderer
    servo_renderer: Renderer
    log: TickLog = field(default_factory=empty_log)
    planning: float = 0.0
    outage: CameraOutage | None = None

    @property
    def name(self) -> str:
        return self.phase.name

    def run(self) -> PhaseOutcome:
        ctx, world = self.ctx, self.ctx.world
        target = world.scene.instrument_name
        facts: dict[str, Any] = {"free_space": {}}
        perception: dict[str, Any] = {"mode": "vision", "instrument": target, "frames_used": 0}
        facts["perception"] = perception
        outage = camera_outage(ctx.scenario, world.time)
        if outage is not None:
            perception["camera_dropout"] = {"start_s": outage.start_s, "end_s": outage.end_s}
        self.outage = outage
        if (failed := self._move(table_scan().q, "the scan pose", facts, "pick_scan")) is not None:
            return failed
        if (failed := self._await("the scan", facts)) is not None:
            return failed
        scan = self._pair()
        perception["frames_used"] += 1
        estimates = perceive_pair(scan)
        estimate = estimates.get(target)
        truth = world.body_pose(target)
        ctx.images["perception_scan"] = overlay(scan, estimate, truth)
        if estimate is None or not estimate.success:
            why = perception_reason(estimates)
            return self._fail(why, f"{target} {why.replace('_', ' ')} from the scan pose", facts)
        perception["scan"] = estimate_facts(estimate, truth)
        start = time.perf_counter()
        plan = plan_top_down_grasp(estimate.X_WI, geometry=above(SERVO_VIEW_RISE_M), like=world.q)
        high = plan_top_down_grasp(
            estimate.X_WI, geometry=above(SERVO_VIEW_RISE_M + APPROACH_RISE_M), like=world.q
        )
        self.planning += time.perf_counter() - start
        if not (plan.success and high.success):
            reason = f"grasp planning: {plan.reason or high.reason}"
            return self._fail("failed", reason, facts)
        if (failed := self._move(high.q[0], "the servo start", facts, "pick_approach")) is not None:
            return failed
        servo = self._servo(estimate.X_WI, plan.q[0])
        perception["ibvs"] = servo_facts(servo)
        perception["frames_used"] += len(servo.frames)
        if servo.last is not None:
            ctx.images["perception_servo"] = overlay(
                servo.last, None, truth, servo.goal_uv, servo.frames[-1].uv
            )
        if servo.state != "converged":
            error = servo.final_error_px
            why = f"IBVS {servo.state} after {servo.time_s:.2f} s (error {error:.1f} px)"
            if servo.dropped:
                why += f"; {servo.dropped} frames without a camera image"
            return self._fail("servo_not_converged", why, facts)
        if (failed := self._await("the pre-grasp view", facts)) is not None:
            return failed
        features = servo.features
        assert isinstance(features, DetectorFeatures)
        # The pose is estimated on a full-size pair of the pre-grasp view.
        final = self._pair() if self.servo_renderer is not self.renderer else servo.last
        assert final is not None
        perception["frames_used"] += int(final is not servo.last)
        if final is not servo.last and features(final) is None:
            features.last_points = None
        if features.last_points is None:
            return self._fail("not_detected", f"{target} lost in the pre-grasp view", facts)
        corners_I = model_corners(final.left_camera, levelled(estimate.X_WI))
        # Seen near, the shaft tells the handle's front from its back: it overrides the scan.
        perception["shaft_reversed_at_pregrasp"] = features.shaft_reversed()
        if features.shaft_reversed():
            corners_I = corners_I[::-1]
        near = corner_pose(features.last_points, corners_I)
        truth = world.body_pose(target)
        perception["pregrasp"] = estimate_facts(near, truth)
        start = time.perf_counter()
        plan = plan_top_down_grasp(near.X_WI, like=world.q)
        self.planning += time.perf_counter() - start
        if not plan.success:
            return self._fail("failed", f"grasp planning: {plan.reason}", facts)
        perception["grasp_offset"] = grasp_offset(plan, plan_top_down_grasp(truth, like=world.q))
        if (failed := self._move(plan.q[0], "the pregrasp", facts, "pick_pregrasp")) is not None:
            return failed
        grasp = execute_grasp(world, plan, name=target, monitors=ctx.options.monitors)
        facts["grasp"] = grasp_facts(grasp)
        self.log = self.log + relabelled(grasp.log, self.name)
        ctx.grasp = grasp
        if grasp.success:
            ctx.X_EI = measure_tool(world)
            return outcome(self.name, self.log, planning_time_s=self.planning, facts=facts)
        status: PhaseStatus = "aborted" if grasp.stop is not None else "failed"
        return self._fail(status, f"grasp failed: {grasp.reason}", facts)

    def _await(self, where: str, facts: dict[str, Any]) -> PhaseOutcome | None:
        """Wait for a camera image (``[faults.camera_dropout]``); a failure when none comes."""
        waited = await_image(self.ctx, self.name, self.outage)
        if waited.log is not None:
            self.log = self.log + waited.log
            dropout = facts["perception"]["camera_dropout"]
            dropout["waited_s"] = dropout.get("waited_s", 0.0) + waited.waited_s
        if waited.seeing:
            return None
        why = f"no camera image at {where} within {waited.waited_s:.2f} s"
        return self._fail("camera_dropout", why, facts)

    def _pair(self) -> StereoPair:
        data = self.ctx.world.data
        assert data is not None
        return self.renderer.stereo(data)

    def _move(
        self, q: np.ndarray, where: str, facts: dict[str, Any], key: str
    ) -> PhaseOutcome | None:
        went = go_to(
            self.ctx,
            self.name,
            q,
            held=False,
            where=where,
            then=[still(self.name, q, PICK_SETTLE_S)],
            speed_fraction=PICK_SPEED_FRACTION,
            payload=False,
        )
        facts["free_space"][key] = went.move.facts()
        self.planning += went.move.plan.planning_time_s
        self.log = self.log + went.log
        if went.ok:
            return None
        return outcome(
            self.name,
            self.log,
            status=went.status,
            reason=went.reason,
            planning_time_s=self.planning,
            facts=facts,
        )

    def _servo(self, X_WI: np.ndarray, q_goal: np.ndarray) -> VisualServo:
        world = self.ctx.world
        data = world.data
        assert data is not None
        camera = self.servo_renderer.camera(data, "stereo_left")
        goal_view = goal_camera(camera, world.q, q_goal, world.scene.X_WB)
        goal = goal_corners(goal_view, levelled(X_WI))
        servo = VisualServo(
            world=world,
            renderer=self.servo_renderer,
            pixel_scale=self.renderer.width / self.servo_renderer.width,
            sees=None if self.outage is None else self.outage.sees,
            features=DetectorFeatures(world.scene.instrument_name, direction=shaft_of(goal)),
            goal_uv=goal,
            controller=arm_controller(None),
            law=IbvsLaw(self.phase.gains),
            phase=self.name,
        )
        monitors = (*self.ctx.options.monitors, ServoMonitor(servo))
        result = run_loop(
            world, servo, round(self.phase.servo_timeout_s / CONTROL_PERIOD), monitors=monitors
        )
        self.log = self.log + result.log
        return servo

    def _fail(self, status: str, reason: str, facts: dict[str, Any]) -> PhaseOutcome:
        """A failed (or aborted) outcome; the perception reasons are the ``reason`` prefix."""
        state: PhaseStatus = "aborted" if status == "aborted" else "failed"
        text = reason if status in ("failed", "aborted") else f"{status}: {reason}"
        facts["perception"]["failure"] = status if status not in ("failed", "aborted") else None
        return outcome(
            self.name,
            self.log,
            status=state,
            reason=text,
            planning_time_s=self.planning,
            facts=facts,
        )


__all__ = [
    "APPROACH_RISE_M",
    "SERVO_GAINS",
    "SERVO_TIMEOUT_S",
    "SERVO_VIEW_RISE_M",
    "VisionPick",
    "perception_reason",
]
