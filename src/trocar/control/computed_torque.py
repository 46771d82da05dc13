"""Computed-torque (inverse-dynamics) control of the arm with PID tracking and saturation.

Control law, per tick, for the reference ``(q_r, qd_r, qdd_r)`` and the measured ``(q, qd)``:

    e = q_r - q,   ed = qd_r - qd,   z = integral of e dt
    v = qdd_r + Kp e + Kd ed + Ki z
    tau_c = M(q) v + h(q, qd)
    tau = clip(alpha M(q) v + h(q, qd), -tau_max, tau_max),  alpha = max a in [0, 1] with
          |a (M v)_i + h_i| <= tau_max_i for every joint i (alpha = 1 when nothing saturates)

``M`` and ``h`` (Coriolis, centrifugal, gravity and the model's viscous joint friction) come from
the controller's own dynamics model (:class:`ArmDynamics`), not from the simulated world. Where the
model is exact and nothing saturates, the closed loop is the linear, decoupled error dynamics
``e''' + Kd e'' + Kp e' + Ki e = 0`` per joint. :meth:`Gains.from_bandwidth` places its three
poles at ``-omega`` (critically damped): ``Kd = 3 omega``, ``Kp = 3 omega^2``, ``Ki = omega^3``;
without the integral term it places a double pole: ``Kd = 2 omega``, ``Kp = omega^2``.

Saturation scales the commanded acceleration ``v`` as a whole (its direction is kept, so the
joints stay decoupled) rather than clipping each torque, which would couple the joints and can
lock a high-gain loop in saturation; a final clip covers a bias ``h`` beyond the limits.

Anti-windup: the integral is frozen on a joint whose torque saturates in this tick (conditional
integration) and is clamped to ``|z| <= integral_limit``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError, TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.robots import iiwa14

BoolArray = npt.NDArray[np.bool_]

#: Default closed-loop bandwidth [rad/s] (a triple pole at -40 rad/s: 6.4 Hz).
DEFAULT_BANDWIDTH = 40.0
#: Default clamp of the integral state [rad s]: ``Ki z`` stays within 12.8 rad/s^2 at 40 rad/s,
#: far above what a 1 kg model error needs (about 1e-5 rad s) and far below the torque limits.
DEFAULT_INTEGRAL_LIMIT = 2e-4


class ArmDynamics(Protocol):
    """A rigid-body model of the arm (joints 1..7) with what it carries.

    All arrays have the 7 arm joints; ``q`` in [rad], ``qd`` in [rad/s], ``qdd`` in [rad/s^2].
    """

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """Joint-space inertia ``M(q)`` (7, 7) [kg m^2], including rotor armature."""
        ...

    def bias(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Bias torque ``h(q, qd)`` (7,) [N m]: Coriolis, centrifugal, gravity, joint friction."""
        ...

    def inverse_dynamics(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        """Torque ``M(q) qdd + h(q, qd)`` (7,) [N m] that produces ``qdd`` at ``(q, qd)``."""
        ...


@dataclass(frozen=True, slots=True)
class Gains:
    """Per-joint gains of the tracking law (see the module docstring).

    Attributes:
        kp: Position gain (7,) [1/s^2].
        kd: Velocity gain (7,) [1/s].
        ki: Integral gain (7,) [1/s^3]; zero disables the integral term.
        integral_limit: Clamp of the integral state (7,) [rad s].
    """

    kp: FloatArray
    kd: FloatArray
    ki: FloatArray
    integral_limit: FloatArray

    def __post_init__(self) -> None:
        """Validate shapes and signs."""
        for name in ("kp", "kd", "ki", "integral_limit"):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != (iiwa14.N_JOINTS,) or not np.all(np.isfinite(value)):
                raise ShapeError(f"{name} must be 7 finite values, got {value.tolist()}")
            if np.any(value < 0.0):
                raise TrocarError(f"{name} must be >= 0 on every joint, got {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_bandwidth(
        cls,
        omega: float | npt.ArrayLike = DEFAULT_BANDWIDTH,
        *,
        integral: bool = True,
        integral_limit: float | npt.ArrayLike = DEFAULT_INTEGRAL_LIMIT,
    ) -> Gains:
        """Critically damped gains for a closed-loop bandwidth ``omega`` [rad/s] (scalar or (7,)).

        With the integral: poles ``(s + omega)^3``, so ``Kd = 3 omega``, ``Kp = 3 omega^2``,
        ``Ki = omega^3``. Without: ``(s + omega)^2``, so ``Kd = 2 omega``, ``Kp = omega^2``.
        """
        w = np.broadcast_to(np.asarray(omega, dtype=np.float64), (iiwa14.N_JOINTS,)).copy()
        if not np.all(w > 0.0):
            raise TrocarError(f"omega must be > 0 rad/s, got {w.tolist()}")
        limit = np.broadcast_to(np.asarray(integral_limit, dtype=np.float64), w.shape).copy()
        if integral:
            return cls(kp=3.0 * w**2, kd=3.0 * w, ki=w**3, integral_limit=limit)
        return cls(kp=w**2, kd=2.0 * w, ki=np.zeros_like(w), integral_limit=limit)


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One tick of the law.

    Attributes:
        tau: Commanded torque after saturation (7,) [N m].
        tau_unsaturated: ``M v + h`` before saturation (7,) [N m].
        saturated: Joints whose unsaturated torque exceeded its limit (7,).
        error: Position error ``q_r - q`` (7,) [rad].
        error_max: Largest ``|q_r - q|`` [rad] (NaN if an error is NaN).
    """

    tau: FloatArray
    tau_unsaturated: FloatArray
    saturated: BoolArray
    error: FloatArray
    error_max: float = math.nan
    #: Whether any of ``saturated`` is set, where the law knows it (else found from it).
    saturated_any: bool | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Fill in ``error_max`` and ``saturated_any`` where they were not given."""
        if math.isnan(self.error_max) and self.error.size:
            object.__setattr__(self, "error_max", float(np.abs(self.error).max()))
        if self.saturated_any is None:
            object.__setattr__(self, "saturated_any", bool(self.saturated.any()))

    @property
    def any_saturated(self) -> bool:
        """Whether any joint was clipped in this tick."""
        return bool(self.saturated_any)


def computed_torque(
    dynamics: ArmDynamics,
    q: FloatArray,
    qd: FloatArray,
    q_ref: FloatArray,
    qd_ref: FloatArray,
    qdd_ref: FloatArray,
    *,
    integral: FloatArray,
    gains: Gains,
    tau_max: FloatArray,
) -> ControlOutput:
    """Evaluate the computed-torque law once (pure: no state is changed).

    ``tau = alpha M(q) (qdd_r + Kp e + Kd ed + Ki z) + h(q, qd)``, ``alpha`` in [0, 1] the largest
    scale that keeps every torque within ``tau_max`` (see the module docstring).

    Args:
        dynamics: The controller's model of the arm.
        q: Measured joint positions (7,) [rad].
        qd: Measured joint velocities (7,) [rad/s].
        q_ref: Reference positions (7,) [rad].
        qd_ref: Reference velocities (7,) [rad/s].
        qdd_ref: Reference accelerations (7,) [rad/s^2].
        integral: Integral of the position error ``z`` (7,) [rad s].
        gains: Tracking gains.
        tau_max: Torque limits (7,) [N m].

    Returns:
        The saturated and unsaturated torques, the saturation flags and the error.
    """
    e, v, error_max = _law(q, qd, q_ref, qd_ref, qdd_ref, integral, gains.kp, gains.kd, gains.ki)
    tau_c = dynamics.inverse_dynamics(q, qd, v)
    saturated, any_saturated = _over(tau_c, tau_max)
    if not any_saturated:
        return ControlOutput(tau_c, tau_c, saturated, e, error_max, False)
    # Scale the commanded acceleration, not each torque: tau = alpha M v + h keeps the direction
    # of v (so the joints stay decoupled) with the largest alpha in [0, 1] inside the limits.
    h = dynamics.bias(q, qd)
    Mv = tau_c - h
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(Mv != 0.0, (tau_max - np.sign(Mv) * h) / np.abs(Mv), np.inf)
    alpha = float(np.clip(room.min(), 0.0, 1.0))
    tau = np.clip(alpha * Mv + h, -tau_max, tau_max)
    return ControlOutput(tau, tau_c, saturated, e, error_max, True)


# The per-joint arithmetic of the law on one tick's vectors, compiled: the same IEEE operations
# in the same order as the numpy expressions they replace (a test checks the bits), one call
# instead of a dozen numpy calls on 7 values.


@compiled
def _law(
    q: FloatArray,
    qd: FloatArray,
    q_ref: FloatArray,
    qd_ref: FloatArray,
    qdd_ref: FloatArray,
    z: FloatArray,
    kp: FloatArray,
    kd: FloatArray,
    ki: FloatArray,
) -> tuple[FloatArray, FloatArray, float]:
    """``e = q_r - q``, ``v = qdd_r + Kp e + Kd (qd_r - qd) + Ki z`` and ``max |e|``."""
    n = q.shape[0]
    e = np.empty(n)
    v = np.empty(n)
    error_max = 0.0
    nan = False
    for i in range(n):
        ei = q_ref[i] - q[i]
        e[i] = ei
        v[i] = ((qdd_ref[i] + kp[i] * ei) + kd[i] * (qd_ref[i] - qd[i])) + ki[i] * z[i]
        size = abs(ei)
        if size != size:
            nan = True
        elif size > error_max:
            error_max = size
    return e, v, math.nan if nan else error_max


@compiled
def _over(tau: FloatArray, tau_max: FloatArray) -> tuple[BoolArray, bool]:
    """``|tau| > tau_max`` per joint, and whether any is."""
    n = tau.shape[0]
    over = np.empty(n, dtype=np.bool_)
    any_over = False
    for i in range(n):
        over[i] = abs(tau[i]) > tau_max[i]
        any_over = any_over or over[i]
    return over, any_over


@compiled
def _integrate(
    z: FloatArray, e: FloatArray, period: float, limit: FloatArray, frozen: BoolArray
) -> FloatArray:
    """``clip(z + period e, -limit, limit)``, ``z`` kept on the ``frozen`` joints."""
    n = z.shape[0]
    out = np.empty(n)
    for i in range(n):
        grown = z[i] if frozen[i] else z[i] + period * e[i]
        low = -limit[i]
        if grown < low:
            grown = low
        if grown > limit[i]:
            grown = limit[i]
        out[i] = grown
    return out


@dataclass(slots=True)
class ComputedTorqueController:
    """Computed-torque controller with integral state, anti-windup and tick timing.

    Args:
        dynamics: The controller's own dynamics model (e.g. the ``ArmDynamicsModel`` of
            ``trocar.sim.dynamics_model``).
        gains: Tracking gains; default :meth:`Gains.from_bandwidth` (40 rad/s, with integral).
        period: Control period [s] (the integral's time step).
        tau_max: Torque limits (7,) [N m]; default the iiwa 14 limits.
    """

    dynamics: ArmDynamics
    gains: Gains = field(default_factory=Gains.from_bandwidth)
    period: float = 1e-3
    tau_max: FloatArray = field(default_factory=lambda: np.array(iiwa14.TAU_MAX))
    _integral: FloatArray = field(init=False, repr=False)
    _tick_ns: list[int] = field(init=False, repr=False)
    _saturated_ticks: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Validate the period and limits and clear the state."""
        if not self.period > 0.0:
            raise TrocarError(f"period must be > 0 s, got {self.period}")
        self.tau_max = np.array(self.tau_max, dtype=np.float64)
        if self.tau_max.shape != (iiwa14.N_JOINTS,) or not np.all(self.tau_max > 0.0):
            raise TrocarError(f"tau_max must be > 0 N m, got {self.tau_max.tolist()}")
        self.reset()

    def reset(self) -> None:
        """Zero the integral, the saturation count and the tick times."""
        self._integral = np.zeros(iiwa14.N_JOINTS)
        self._tick_ns = []
        self._saturated_ticks = 0

    def update(
        self,
        q: FloatArray,
        qd: FloatArray,
        q_ref: FloatArray,
        qd_ref: FloatArray,
        qdd_ref: FloatArray,
    ) -> ControlOutput:
        """One control tick: evaluate the law, then advance the integral (see module docstring).

        Args:
            q: Measured joint positions (7,) [rad].
            qd: Measured joint velocities (7,) [rad/s].
            q_ref: Reference positions (7,) [rad].
            qd_ref: Reference velocities (7,) [rad/s].
            qdd_ref: Reference accelerations (7,) [rad/s^2].

        Returns:
            The torque command of this tick.
        """
        start = time.perf_counter_ns()
        out = computed_torque(
            self.dynamics,
            q,
            qd,
            q_ref,
            qd_ref,
            qdd_ref,
            integral=self._integral,
            gains=self.gains,
            tau_max=self.tau_max,
        )
        saturated = out.any_saturated
        self._integral = _integrate(
            self._integral, out.error, self.period, self.gains.integral_limit, out.saturated
        )
        self._tick_ns.append(time.perf_counter_ns() - start)
        self._saturated_ticks += int(saturated)
        return out

    @property
    def integral(self) -> FloatArray:
        """Current integral state ``z`` (7,) [rad s] (a copy)."""
        return self._integral.copy()

    @property
    def saturated_ticks(self) -> int:
        """Number of ticks since :meth:`reset` in which any joint saturated."""
        return self._saturated_ticks

    @property
    def tick_times_s(self) -> FloatArray:
        """Wall time of each :meth:`update` since :meth:`reset` [s]."""
        return np.asarray(self._tick_ns, dtype=np.float64) * 1e-9
