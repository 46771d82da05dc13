"""The teleoperation's tick: the tip target to joint torques, exact about the trocar point.

Every control period (1 kHz) :class:`TeleopController` takes the filtered tip target ``p`` of its
:class:`~trocar.teleop.commander.TipCommander` (or of the retraction) and solves the exact pivot
IK: the shaft direction is ``d = (p - f) / |p - f|`` through the trocar point ``f``, the tool
rotation is the last one swung by the smallest rotation that takes its z onto ``d`` (the roll
changes as little as it can), and ``q = ik(X_WB^-1 X_WT X_ET^-1, psi, gc)`` at the arm angle and
global configuration the teleoperation started with. Velocity and acceleration references are
the finite differences of successive references. The adaptive RCM loop
(:class:`~trocar.control.rcm_loop.RcmLoop`, 100 Hz, the tracker's pose) corrects the reference
for the tool's give in the hand, and computed torque tracks it, as in the planned phases.

A target the arm cannot reach (no IK solution, or a joint beyond its limits) is not taken: the
last reachable reference is held and :attr:`TeleopController.unreachable` counts the ticks.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt

from trocar.control.rcm_loop import RcmLoop, RcmLoopOptions
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose, make_pose
from trocar.kinematics import fk
from trocar.kinematics.inverse import ik_configuration
from trocar.kinematics.redundancy import arm_angle
from trocar.rcm.frames import swing
from trocar.rcm.pivot import PortSetup
from trocar.robots import iiwa14
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.motion import arm_controller, tip_frame
from trocar.teleop.commander import TipCommander


def pivot_ik(
    setup: PortSetup, R_WT: FloatArray, p: FloatArray, psi: float, gc: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """Joints that put the tip at ``p`` [m] with the shaft through the trocar point.

    Returns:
        The joints (7,) [rad] and the tool rotation used (3, 3), or None where ``p`` is at the
        trocar point or out of reach (no solution, or beyond the joint limits).
    """
    f = setup.X_WF[:3, 3]
    d = p - f
    norm = float(np.linalg.norm(d))
    if norm < 1e-6:
        return None
    R = swing(R_WT[:, 2], d / norm) @ R_WT
    X_BE = invert_pose(setup.X_WB) @ make_pose(R, p) @ invert_pose(setup.X_ET)
    q = np.asarray(ik_configuration(X_BE, psi, gc), dtype=np.float64)
    if not np.all(np.isfinite(q)) or np.any(np.abs(q) > np.asarray(iiwa14.Q_MAX)):
        return None
    return q, R


class TeleopController:
    """Tracks the commander's tip target under the RCM (see the module docstring).

    Args:
        setup: The port and the measured tool-in-hand transform of the entry.
        commander: The tip target's source.
        q0: Where the arm is [rad] (its arm angle and configuration are kept).
        X_EI: The measured instrument body in the flange frame (the controller's payload).
        roll: The roll of the tip frame the RCM loop measures the tool with [rad].
        hand: The hand servo targets to hold (4,) [rad].
        rcm_loop: Whether a new RCM loop corrects the reference (False: it only measures).
        loop: An RCM loop to go on with (the insertion's: its estimates converged) instead.
    """

    def __init__(
        self,
        setup: PortSetup,
        commander: TipCommander,
        *,
        q0: npt.ArrayLike,
        X_EI: FloatArray,
        roll: float,
        hand: npt.ArrayLike,
        rcm_loop: bool = True,
        loop: RcmLoop | None = None,
    ) -> None:
        """Start from the arm's pose, at rest."""
        self.setup, self.commander = setup, commander
        q = np.asarray(q0, dtype=np.float64).reshape(7)
        self.controller = arm_controller(X_EI)
        self.rcm = loop or RcmLoop(
            X_WB=setup.X_WB, X_ET=setup.X_ET, fulcrum=setup.X_WF[:3, 3],
            options=RcmLoopOptions(enabled=rcm_loop),
        )  # fmt: skip
        self.tip = tip_frame(roll)
        self.hand = np.asarray(hand, dtype=np.float64).reshape(4)
        X_WT = setup.X_WB @ fk(q) @ setup.X_ET
        self.R_WT = np.asarray(X_WT[:3, :3])
        self.psi = float(arm_angle(q))
        self.gc = np.where(q[[1, 3, 5]] >= 0.0, 1.0, -1.0)
        self.q_ref, self.qd_ref = q.copy(), np.zeros(7)
        self.target = np.asarray(X_WT[:3, 3])
        self.phase = "pivot"
        self.unreachable = 0
        self._retraction: tuple[FloatArray, float, float, float] | None = None
        self._k_retract = 0

    def retract(self, height: float, speed: float) -> float:
        """From the next tick, pull the tip out along the shaft to ``height`` [m] above the port.

        Returns:
            The retraction's duration [s] (a smooth rest-to-rest profile at peak ``1.5 speed``).
        """
        f = self.setup.X_WF[:3, 3]
        d = self.R_WT[:, 2]
        depth = float((self.target - f) @ d)
        duration = max((depth + height) / speed, 0.2)
        self._retraction = (d, depth, -height, duration)
        self._k_retract = 0
        self.phase = "retraction"
        return duration

    def _next_target(self) -> FloatArray:
        if self._retraction is None:
            return self.commander.step()
        d, h0, h1, duration = self._retraction
        s = min(self._k_retract * CONTROL_PERIOD / duration, 1.0)
        self._k_retract += 1
        h = h0 + (h1 - h0) * (3 * s**2 - 2 * s**3)
        return np.asarray(self.setup.X_WF[:3, 3] + h * d)

    def command(self, k: int, sample: WorldSample) -> Command:
        """The torques of this tick (see the module docstring)."""
        start = time.perf_counter_ns()
        target = self._next_target()
        if self._retraction is not None:  # along the fixed shaft: a pure translation
            X_BE = invert_pose(self.setup.X_WB) @ make_pose(self.R_WT, target)
            q = ik_configuration(X_BE @ invert_pose(self.setup.X_ET), self.psi, self.gc)
            solved = (
                (np.asarray(q, dtype=np.float64), self.R_WT) if np.all(np.isfinite(q)) else None
            )
        else:
            solved = pivot_ik(self.setup, self.R_WT, target, self.psi, self.gc)
        if solved is None:
            self.unreachable += 1
            q_plan = self.q_ref
        else:
            q_plan, self.R_WT = solved
            self.target = target
        qd = (q_plan - self.q_ref) / CONTROL_PERIOD
        qdd = (qd - self.qd_ref) / CONTROL_PERIOD
        self.q_ref, self.qd_ref = q_plan, qd
        X_WI = sample.X_WI
        step = self.rcm.step(
            q_plan, psi=self.psi, gc=self.gc, axis_point=X_WI[:3, 3],
            axis_direction=X_WI[:3, 2], tool_pose=X_WI @ self.tip, q_measured=sample.q,
        )  # fmt: skip
        dynamics = self.controller.dynamics
        if isinstance(dynamics, ArmDynamicsModel):
            dynamics.set_hand_qpos(sample.hand_qpos)
        out = self.controller.update(sample.q, sample.qd, step.q, qd, qdd)
        return Command(
            tau=out.tau,
            hand=self.hand,
            phase=self.phase,
            q_ref=step.q,
            tip_ref=self.target.copy(),
            q_error_max=float(np.abs(out.error).max()),
            rcm_correction=float(np.linalg.norm(step.correction)),
            saturated=out.any_saturated,
            ik_failed=not step.success,
            tick_s=(time.perf_counter_ns() - start) * 1e-9,
        )


__all__ = ["TeleopController", "pivot_ik"]
