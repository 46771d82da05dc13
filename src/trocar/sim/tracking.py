"""Joint-trajectory tracking: a sampled 1 kHz reference run on the World by a torque controller."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.errors import ShapeError, TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.planning.trajectory import SampledTrajectory
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.loop import run_loop
from trocar.sim.world import CONTROL_PERIOD, World


@dataclass(frozen=True, slots=True)
class TrackingResult:
    """What a tracking run logged, one row per control tick ``k`` (time ``t_k = k * 1 ms``).

    Attributes:
        t: Tick times (n,) [s].
        q: Measured arm positions at each tick, before its command (n, 7) [rad].
        qd: Measured arm velocities (n, 7) [rad/s].
        tau: Commanded (saturated) torques (n, 7) [N m].
        error: Position error ``q_ref - q`` (n, 7) [rad].
        saturated_ticks: Ticks in which the controller saturated any joint.
        tick_times_s: Controller compute time of each tick (n,) [s].
        wall_s: Wall time of the whole loop (control + physics) [s].
        mujoco_warnings: MuJoCo warnings counted during the run.
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    tau: FloatArray
    error: FloatArray
    saturated_ticks: int
    tick_times_s: FloatArray
    wall_s: float
    mujoco_warnings: int

    @property
    def max_error(self) -> float:
        """Largest absolute joint error over the run [rad]."""
        return float(np.abs(self.error).max())

    @property
    def rms_error(self) -> FloatArray:
        """Root-mean-square error per joint (7,) [rad]."""
        return np.asarray(np.sqrt(np.mean(self.error**2, axis=0)))

    @property
    def tick_p50_s(self) -> float:
        """Median controller tick time [s]."""
        return float(np.percentile(self.tick_times_s, 50))

    @property
    def tick_p99_s(self) -> float:
        """99th-percentile controller tick time [s]."""
        return float(np.percentile(self.tick_times_s, 99))

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time (> 1 is faster than real time)."""
        return self.t.size * CONTROL_PERIOD / self.wall_s


def track(
    world: World,
    controller: ComputedTorqueController,
    q_ref: npt.ArrayLike,
    qd_ref: npt.ArrayLike,
    qdd_ref: npt.ArrayLike,
    *,
    hand_ctrl: npt.ArrayLike | None = None,
    reset: bool = True,
) -> TrackingResult:
    """Run a reference sampled at the 1 ms control period on the world.

    Tick ``k`` reads ``(q_k, qd_k)``, computes ``tau_k`` for reference row ``k`` and steps the world
    one period (:func:`~trocar.sim.loop.run_loop` with a
    :class:`~trocar.sim.controllers.JointTracker`).
    Where the controller's model is an :class:`~trocar.sim.dynamics_model.ArmDynamicsModel`, its
    hand joints are set to the world's measured hand joints each tick.

    Args:
        world: The world; reset to the reference's first row unless ``reset`` is false.
        controller: The torque controller; reset before the run.
        q_ref: Reference positions (n, 7) [rad].
        qd_ref: Reference velocities (n, 7) [rad/s].
        qdd_ref: Reference accelerations (n, 7) [rad/s^2].
        hand_ctrl: Hand servo targets held during the run (4,) [rad]; default open.
        reset: Reset the world to ``(q_ref[0], qd_ref[0])`` first.

    Returns:
        The logged run.

    Raises:
        ShapeError: The reference arrays differ in shape or are not (n, 7).
        TrocarError: The controller period is not the world's control period.
    """
    refs = [
        as_float_array(a, name, trailing=(7,))
        for a, name in ((q_ref, "q_ref"), (qd_ref, "qd_ref"), (qdd_ref, "qdd_ref"))
    ]
    if any(r.ndim != 2 or r.shape != refs[0].shape for r in refs):
        raise ShapeError(
            f"q_ref, qd_ref, qdd_ref must share one (n, 7) shape: {[r.shape for r in refs]}"
        )
    if abs(controller.period - CONTROL_PERIOD) > 1e-15:
        raise TrocarError(f"controller period {controller.period} s must be {CONTROL_PERIOD} s")
    qr, qdr, qddr = refs
    n = qr.shape[0]
    if reset:
        world.reset(qr[0], qdr[0])
    reference = JointReference(
        phase=np.array(["track"] * n, dtype=np.str_),
        q=qr,
        qd=qdr,
        qdd=qddr,
        hand=np.zeros((n, 4)) if hand_ctrl is None else np.tile(np.asarray(hand_ctrl), (n, 1)),
        tip_ref=np.full((n, 3), np.nan),
        gc=np.zeros((n, 3)),
        constrained=np.zeros(n, dtype=np.bool_),
    )
    log = run_loop(world, JointTracker(reference, controller), n).log
    q = np.asarray(log["q"], dtype=np.float64)
    return TrackingResult(
        t=np.arange(n, dtype=np.float64) * CONTROL_PERIOD,
        q=q,
        qd=np.asarray(log["qd"], dtype=np.float64),
        tau=np.asarray(log["tau"], dtype=np.float64),
        error=np.asarray(log["q_ref"], dtype=np.float64) - q,
        saturated_ticks=log.saturated_ticks,
        tick_times_s=controller.tick_times_s,
        wall_s=log.wall_s,
        mujoco_warnings=log.warnings,
    )


def track_sampled(
    world: World, controller: ComputedTorqueController, reference: SampledTrajectory
) -> TrackingResult:
    """:func:`track` on a planner trajectory sampled at 1 ms (``Trajectory.sample(1e-3)``).

    Raises:
        TrocarError: The samples are not 1 ms apart (the last may be closer).
    """
    steps = np.diff(reference.t)
    # The last sample may close the trajectory at its exact end, less than a period after the one
    # before it.
    if not (np.allclose(steps[:-1], CONTROL_PERIOD, atol=1e-9) and np.all(steps[-1:] > 0.0)):
        raise TrocarError(f"the reference must be sampled every {CONTROL_PERIOD} s")
    return track(world, controller, reference.q, reference.qd, reference.qdd)
