"""Visual servoing of the arm in the tick loop: IBVS from the hand's stereo images.

:class:`VisualServo` is a :class:`~trocar.sim.loop.Controller`. Every ``period_ticks`` control
ticks (30 Hz at the 1 kHz control rate by default) it renders the hand's stereo pair in the
world's current state, asks its ``features`` callable for the image points of the target in the
left image and their depths (from stereo), and turns the error to the goal points into a camera
twist with :class:`~trocar.control.ibvs.IbvsLaw` (``v_x, v_y, v_z, w_z``); the tilt ``w_x, w_y``
keeps the optical axis on ``view_axis`` (straight down by default) with gain ``k_tilt``. The
twist becomes joint rates through the flange Jacobian
(:func:`~trocar.control.ibvs.camera_to_joint_rates`), held until the next image; the joint
reference integrates them tick by tick and a computed-torque controller tracks it.

The servo converges when the largest pixel error of a frame is at most ``tolerance_px`` (in
pixels of the full-size image when the servo's frames are rendered smaller, ``pixel_scale``); it is
lost when the features are missing or not finite in ``patience`` frames in a row (no NaN
reaches the torque controller: meanwhile the reference stops where it is).
:class:`ServoMonitor` ends the tick loop on either.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.ibvs import IbvsLaw, camera_to_joint_rates, pixel_error
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk, jacobian
from trocar.sim.loop import Command
from trocar.sim.render import CameraModel, Renderer, StereoPair
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD, World

#: Servo frame rate [Hz] (one stereo pair per frame).
CAMERA_RATE_HZ = 30.0


@dataclass(frozen=True, slots=True)
class Features:
    """The target's image points in the left image and their depths.

    Attributes:
        uv: Points (N, 2) [px] in the order of the goal points.
        Z: Depths along the left camera's optical axis (N,) [m].
    """

    uv: FloatArray
    Z: FloatArray


#: Gives the features of a stereo pair, or None when the target is not seen.
FeatureSource = Callable[[StereoPair], Features | None]


@dataclass(frozen=True, slots=True)
class ServoFrame:
    """One servo frame: time [s], largest error [full-size px] (NaN: lost), points [servo px]."""

    t: float
    error_px: float
    uv: FloatArray


@dataclass
class VisualServo:
    """IBVS of the hand's camera as a tick-loop controller (see the module docstring).

    Args:
        world: The world whose state is rendered.
        renderer: The offscreen renderer of the world's model.
        features: The target's points and depths in a stereo pair.
        goal_uv: Where the points should be in the left image (N, 2) [px].
        controller: The torque controller (reset at the first tick).
        law: The IBVS law (reset at the first tick).
        phase: The phase name the ticks are logged under.
        tolerance_px: Convergence threshold on the largest pixel error [px].
        period_ticks: Control ticks per servo frame.
        k_tilt: Gain of the optical axis' alignment with ``view_axis`` [1/s].
        view_axis: Wanted optical axis in the world (3,) (unit).
        patience: Consecutive frames without usable features before the servo is lost (the arm
            holds still meanwhile).
        pixel_scale: Size of one pixel of the servo's images in pixels of the full-size image
            (the renderer may draw the servo's frames smaller): the frames' errors and
            ``tolerance_px`` are in full-size pixels.
        sees: Whether the cameras deliver an image at a simulated time [s] (None: always). A
            frame without an image is not rendered; the arm holds still (counted in
            ``dropped``, not as a miss).
    """

    world: World
    renderer: Renderer
    features: FeatureSource
    goal_uv: FloatArray
    controller: ComputedTorqueController
    law: IbvsLaw = field(default_factory=IbvsLaw)
    phase: str = "servo"
    tolerance_px: float = 2.0
    period_ticks: int = round(1.0 / (CAMERA_RATE_HZ * CONTROL_PERIOD))
    k_tilt: float = 4.0
    view_axis: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    patience: int = 3
    pixel_scale: float = 1.0
    sees: Callable[[float], bool] | None = None
    dropped: int = 0
    frames: list[ServoFrame] = field(default_factory=list)
    state: Literal["running", "converged", "lost"] = "running"
    first: StereoPair | None = None
    last: StereoPair | None = None
    _q_ref: FloatArray | None = None
    _qd_ref: FloatArray = field(default_factory=lambda: np.zeros(7))
    _missed: int = 0

    def command(self, k: int, sample: WorldSample) -> Command:
        """Render and servo on the frame ticks, integrate and track the reference every tick."""
        if not bool(np.all(np.isfinite(self.goal_uv))):
            self.state = "lost"
        if self._q_ref is None or k == 0:
            self._q_ref = np.array(sample.q)
            self.controller.reset()
            self.law.reset()
        if k % self.period_ticks == 0 and self.state == "running":
            if self.sees is None or self.sees(sample.t):
                self._qd_ref = self._frame(sample)
            else:
                self.dropped += 1
                self._qd_ref = np.zeros(7)
        self._q_ref = self._q_ref + self._qd_ref * CONTROL_PERIOD
        out = self.controller.update(sample.q, sample.qd, self._q_ref, self._qd_ref, np.zeros(7))
        return Command(
            tau=out.tau,
            hand=self.world.hand_targets,
            phase=self.phase,
            q_ref=np.array(self._q_ref),
            tip_ref=np.full(3, np.nan),
            q_error_max=float(np.abs(out.error).max()),
            saturated=out.any_saturated,
        )

    def _frame(self, sample: WorldSample) -> FloatArray:
        """Joint rates (7,) [rad/s] from a new stereo pair (zero when lost or converged)."""
        data = self.world.data
        assert data is not None
        pair = self.renderer.stereo(data)
        self.first = self.first or pair
        self.last = pair
        seen = self.features(pair)
        usable = (
            seen is not None
            and seen.uv.shape == self.goal_uv.shape
            and bool(np.all(np.isfinite(seen.uv)))
            and bool(np.all(np.isfinite(seen.Z) & (seen.Z > 0.0)))
        )
        if not usable or seen is None:
            self.frames.append(ServoFrame(pair.t, float("nan"), np.full_like(self.goal_uv, np.nan)))
            self._missed += 1
            if self._missed >= self.patience:
                self.state = "lost"
            return np.zeros(7)
        self._missed = 0
        error = pixel_error(seen.uv, self.goal_uv) * self.pixel_scale
        self.frames.append(ServoFrame(pair.t, error, np.array(seen.uv)))
        if error <= self.tolerance_px:
            self.state = "converged"
            return np.zeros(7)
        camera = pair.left_camera
        twist = self.law.twist(pair.t, seen.uv, self.goal_uv, seen.Z, camera.K)
        twist[3:5] = self._tilt(camera)[:2]
        rates = joint_rates(twist, camera, self.world, sample.q)
        if not bool(np.all(np.isfinite(rates))):
            self.state = "lost"
            return np.zeros(7)
        return rates

    def _tilt(self, camera: CameraModel) -> FloatArray:
        """Angular velocity (3,) in C that turns the optical axis toward ``view_axis``."""
        R_WC = camera.X_WC[:3, :3]
        w_W = self.k_tilt * np.cross(R_WC[:, 2], self.view_axis)
        return np.asarray(R_WC.T @ w_W, dtype=float)

    @property
    def time_s(self) -> float:
        """Simulated time from the first frame to the last [s]."""
        return self.frames[-1].t - self.frames[0].t if self.frames else 0.0

    @property
    def final_error_px(self) -> float:
        """The last frame's largest pixel error [px] (NaN: none or lost)."""
        return self.frames[-1].error_px if self.frames else float("nan")


def joint_rates(
    twist_C: FloatArray, camera: CameraModel, world: World, q: npt.ArrayLike
) -> FloatArray:
    """Joint rates (7,) [rad/s] that give the camera ``twist_C`` (6,) at configuration ``q``."""
    X_WB = np.asarray(world.scene.X_WB)
    R_WB = X_WB[:3, :3]
    X_WE = X_WB @ fk(q)
    J = jacobian(q)
    J_W = np.vstack([R_WB @ J[:3], R_WB @ J[3:]])
    return camera_to_joint_rates(
        twist_C,
        R_WC=camera.X_WC[:3, :3],
        p_WC=camera.X_WC[:3, 3],
        p_WE=X_WE[:3, 3],
        J_E=J_W,
    )


@dataclass
class ServoMonitor:
    """Ends the tick loop when the servo has converged or lost its target."""

    servo: VisualServo
    name: str = "ibvs"

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """The servo's state when it is no longer running."""
        return None if self.servo.state == "running" else self.servo.state


def projected_features(points_W: FloatArray) -> FeatureSource:
    """Features of known world points (N, 3) [m], projected into the left camera (tests, bench)."""

    def source(pair: StereoPair) -> Features:
        camera = pair.left_camera
        P_C = (points_W - camera.X_WC[:3, 3]) @ camera.X_WC[:3, :3]
        return Features(uv=camera.project(points_W), Z=P_C[:, 2])

    return source


__all__ = [
    "CAMERA_RATE_HZ",
    "FeatureSource",
    "Features",
    "ServoFrame",
    "ServoMonitor",
    "VisualServo",
    "joint_rates",
    "projected_features",
]
