"""Controllers of the tick loop: a sampled joint reference tracked by computed torque.

:class:`JointTracker` implements :class:`~trocar.sim.loop.Controller`: row ``k`` of a
:class:`JointReference` (positions, velocities, accelerations, hand targets, planned tip) is tracked
by a :class:`~trocar.control.computed_torque.ComputedTorqueController` whose dynamics model
(:class:`~trocar.sim.dynamics_model.ArmDynamicsModel`) follows the measured hand joints. Where the
reference marks a tick as RCM-constrained, an :class:`~trocar.control.rcm_loop.RcmLoop` corrects the
joint reference first, from the tracker's instrument pose and the measured joints (paper Fig. 9);
the loop restarts (:meth:`~trocar.control.rcm_loop.RcmLoop.reset`) at the first tick of every run
of constrained ticks. A delayed tracker pose is paired with the joints measured at its time stamp
(``tracker_age_s``), so that the tool-in-hand estimate compares poses of one instant, and the loop
is told its age (it updates once per new measurement).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.rcm_loop import RcmLoop
from trocar.errors import ShapeError
from trocar.geometry import single
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import arm_angle
from trocar.planning.trajectory import SampledTrajectory
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample

#: Joint samples kept to pair a delayed tracker pose with the joints of its time (0.5 s).
HISTORY_TICKS = 500


@dataclass(frozen=True)
class JointReference:
    """What to track, one row per control tick.

    Attributes:
        phase: Phase name of each tick (n,).
        q: Joint positions (n, 7) [rad].
        qd: Joint velocities (n, 7) [rad/s].
        qdd: Joint accelerations (n, 7) [rad/s^2].
        hand: Hand servo targets (n, 4) [rad].
        tip_ref: Planned tip (n, 3) [m] in W (NaN where none is planned).
        gc: Global configuration signs (n, 3) of the plan at each tick: the RCM loop corrects
            the ticks whose ``constrained`` is set with the arm angle of ``q`` and these signs.
        constrained: Ticks the RCM loop corrects (n,).
    """

    phase: npt.NDArray[np.str_]
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    hand: FloatArray
    tip_ref: FloatArray
    gc: FloatArray
    constrained: npt.NDArray[np.bool_]

    def __post_init__(self) -> None:
        """Check that every array has one row per tick."""
        n = self.phase.shape[0]
        shapes = {
            "q": (n, 7),
            "qd": (n, 7),
            "qdd": (n, 7),
            "hand": (n, 4),
            "tip_ref": (n, 3),
            "gc": (n, 3),
            "constrained": (n,),
        }
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ShapeError(
                    f"reference {name} must have shape {shape}, got {getattr(self, name).shape}"
                )

    @property
    def n(self) -> int:
        """Number of ticks."""
        return int(self.phase.shape[0])

    @classmethod
    def from_sampled(
        cls,
        sampled: SampledTrajectory,
        *,
        hand: npt.ArrayLike,
        tip_ref: FloatArray | None = None,
        gc: FloatArray | None = None,
        constrained: npt.NDArray[np.bool_] | None = None,
    ) -> JointReference:
        """A reference from a sampled plan.

        Args:
            sampled: The plan at the control period.
            hand: Hand targets, (4,) held throughout or (n, 4) per tick [rad].
            tip_ref: Planned tip per tick (n, 3) [m]; default NaN (none).
            gc: Configuration signs per tick (n, 3); default zeros.
            constrained: RCM-corrected ticks (n,); default none.
        """
        n = sampled.t.size
        return cls(
            phase=np.asarray(sampled.phase, dtype=np.str_),
            q=sampled.q,
            qd=sampled.qd,
            qdd=sampled.qdd,
            hand=np.array(np.broadcast_to(np.asarray(hand, dtype=np.float64), (n, 4))),
            tip_ref=np.full((n, 3), np.nan) if tip_ref is None else tip_ref,
            gc=np.zeros((n, 3)) if gc is None else gc,
            constrained=np.zeros(n, dtype=np.bool_) if constrained is None else constrained,
        )


class JointTracker:
    """Computed-torque tracking of a :class:`JointReference`, RCM-corrected where it says so.

    Args:
        reference: The ticks to track.
        controller: The torque controller (reset here).
        rcm: The RCM loop of the constrained ticks (None: they are tracked as planned).
        tip: The tip frame in the instrument body frame (4, 4) the RCM loop measures the tool
            with (``X_WT = X_WI tip``); needed with ``rcm``.
        reset: Whether to reset the controller (its integral) first; False continues a
            controller that tracked the previous piece of one motion.
        hand: A hand controller that gives the hand targets from each sample (e.g. tactile force
            loops); default the reference's targets.
    """

    def __init__(
        self,
        reference: JointReference,
        controller: ComputedTorqueController,
        *,
        rcm: RcmLoop | None = None,
        tip: FloatArray | None = None,
        reset: bool = True,
        hand: Callable[[WorldSample], FloatArray] | None = None,
    ) -> None:
        """Reset the controller and precompute the planned arm angles."""
        self.reference = reference
        self.controller = controller
        if reset:
            controller.reset()
        self.hand = hand
        self.rcm = rcm
        self.tip = np.eye(4) if tip is None else tip
        dynamics = controller.dynamics
        self._model = dynamics if isinstance(dynamics, ArmDynamicsModel) else None
        active = reference.constrained & np.any(reference.gc != 0.0, axis=1)
        self._constrained = active if rcm is not None else np.zeros_like(active)
        self._psi = arm_angle(reference.q) if self._constrained.any() else np.zeros(reference.n)
        self._looping = False
        self._phases: list[str] = reference.phase.tolist()
        self._rcm_ticks: list[bool] = self._constrained.tolist()
        self._history: deque[FloatArray] = deque(maxlen=HISTORY_TICKS)

    def _q_at(self, sample: WorldSample, period: float) -> tuple[FloatArray, int]:
        """The measured joints when the tracker measured ``sample.X_WI``, and its age in ticks.

        The history holds the joints of every tick, the newest last: those ``age`` ticks back
        are the tracker's time stamp's (the oldest kept ones for an older stamp).
        """
        if sample.tracker_age_s <= 0.0:
            return sample.q, 0
        age = round(sample.tracker_age_s / period)
        return self._history[max(-len(self._history), -1 - age)], age

    def command(self, k: int, sample: WorldSample) -> Command:
        """Track row ``k`` of the reference (see the module docstring)."""
        r = self.reference
        start = time.perf_counter_ns()
        q_ref = r.q[k]
        correction = 0.0
        ik_failed = False
        if self.rcm is not None:
            self._history.append(sample.q)
        if self._rcm_ticks[k] and self.rcm is not None:
            if not self._looping:
                self.rcm.reset()
                self._looping = True
            X_WI = sample.X_WI
            q_stamp, age = self._q_at(sample, self.rcm.control_period)
            step = self.rcm.step(
                q_ref,
                psi=float(self._psi[k]),
                gc=r.gc[k],
                axis_point=X_WI[:3, 3],
                axis_direction=X_WI[:3, 2],
                tool_pose=X_WI @ self.tip,
                q_measured=q_stamp,
                wall_force=sample.wall_force_vec if sample.wall_active else None,
                measured=sample.tracker_ok,
                age_ticks=age,
                q_now=sample.q,
            )
            ik_failed = not step.success
            q_ref = step.q
            correction = single.norm(step.correction)
        else:
            self._looping = False
        hand = r.hand[k] if self.hand is None else self.hand(sample)
        if self._model is not None:
            self._model.set_hand_qpos(sample.hand_qpos)
        out = self.controller.update(sample.q, sample.qd, q_ref, r.qd[k], r.qdd[k])
        tick = (time.perf_counter_ns() - start) * 1e-9
        return Command(
            tau=out.tau,
            hand=hand,
            phase=self._phases[k],
            q_ref=q_ref,
            tip_ref=r.tip_ref[k],
            q_error_max=out.error_max,
            rcm_correction=correction,
            saturated=out.any_saturated,
            ik_failed=ik_failed,
            tick_s=tick,
        )


__all__ = ["JointReference", "JointTracker"]
