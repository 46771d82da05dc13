"""Image-based visual servoing (IBVS): a PID law on image points and its map to joint rates.

Features are N image points ``s = (u_1, v_1, ..., u_N, v_N)`` [px] of a calibrated pinhole camera
(intrinsics ``K``, OpenCV axes: x right, y down, z forward). In normalised coordinates
``x = (u - c_x) / f``, ``y = (v - c_y) / f`` a point at depth ``Z`` [m] moves with the camera's
twist ``(v_C, w_C)`` (expressed in C) as ``[xdot, ydot] = L(x, y, Z) [v_C; w_C]`` with the
interaction matrix (Chaumette and Hutchinson, 2006)

    L = [[-1/Z,    0, x/Z,     x y, -(1 + x^2),  y],
         [   0, -1/Z, y/Z, 1 + y^2,      -x y,  -x]].

The law drives the error ``e = s - s*`` (in normalised units) to zero with the PID twist

    (v_C, w_C) = -L_a^+ (k_p e + k_i int e dt + k_d de/dt),

where ``L_a`` keeps the columns of the ``controlled`` axes (by default the four of a top-down
view: ``v_x, v_y, v_z, w_z``; the tilt ``w_x, w_y`` is held by the caller). With ``k_i = k_d = 0``
and a constant, exact ``L`` the error decays as ``e(t) = e(0) exp(-k_p t)``.

:func:`camera_to_joint_rates` maps the camera twist to joint rates of the arm through the
flange Jacobian: the flange's linear velocity is ``v_E = v_C + w x (p_E - p_C)`` (W), and
``qdot = J^T (J J^T + lambda^2 I)^-1 [v_E; w]`` (damped least squares).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError, TrocarError
from trocar.geometry.arrays import FloatArray

#: Camera twist components, in order.
TWIST_AXES = ("vx", "vy", "vz", "wx", "wy", "wz")
#: The axes a top-down view servoes (the tilt is held separately).
TOP_DOWN_AXES = ("vx", "vy", "vz", "wz")


def normalised(uv: npt.ArrayLike, K: npt.ArrayLike) -> FloatArray:
    """Normalised image coordinates (N, 2) of pixel points (N, 2) [px] for intrinsics ``K``."""
    p = np.atleast_2d(np.asarray(uv, dtype=float))
    k = np.asarray(K, dtype=float)
    return np.column_stack([(p[:, 0] - k[0, 2]) / k[0, 0], (p[:, 1] - k[1, 2]) / k[1, 1]])


def interaction_matrix(xy: npt.ArrayLike, Z: npt.ArrayLike) -> FloatArray:
    """Stacked interaction matrix (2N, 6) of N normalised points (N, 2) at depths Z (N,) [m].

    Raises:
        ShapeError: The shapes do not match.
        TrocarError: A depth is not finite and positive.
    """
    p = np.atleast_2d(np.asarray(xy, dtype=float))
    z = np.atleast_1d(np.asarray(Z, dtype=float))
    if p.ndim != 2 or p.shape[1] != 2 or z.shape != (p.shape[0],):
        raise ShapeError(f"points must be (N, 2) and depths (N,), got {p.shape} and {z.shape}")
    if not np.all(np.isfinite(z) & (z > 0.0)):
        raise TrocarError(f"feature depths must be finite and > 0 m, got {z}")
    x, y = p[:, 0], p[:, 1]
    L = np.zeros((2 * len(p), 6))
    L[0::2] = np.column_stack([-1.0 / z, 0.0 * z, x / z, x * y, -(1.0 + x * x), y])
    L[1::2] = np.column_stack([0.0 * z, -1.0 / z, y / z, 1.0 + y * y, -x * y, -x])
    return L


@dataclass(frozen=True, slots=True)
class IbvsGains:
    """Gains of the IBVS law.

    Attributes:
        kp: Proportional gain [1/s] (the error's exponential rate with an exact model).
        ki: Integral gain [1/s^2].
        kd: Derivative gain [-].
        v_max: Largest camera speed [m/s] (the twist is scaled down to it).
        w_max: Largest camera angular speed [rad/s].
        integral_max: Bound of each integral component [normalised units * s] (anti-windup).
    """

    kp: float = 4.0
    ki: float = 0.0
    kd: float = 0.0
    v_max: float = 0.15
    w_max: float = 0.8
    integral_max: float = 0.05

    def __post_init__(self) -> None:
        """Reject negative or non-finite gains and non-positive limits."""
        for name in ("kp", "ki", "kd", "integral_max"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise TrocarError(f"IBVS gain {name} must be a finite value >= 0, got {value}")
        for name in ("v_max", "w_max"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise TrocarError(f"IBVS limit {name} must be a finite value > 0, got {value}")


@dataclass
class IbvsLaw:
    """The PID IBVS law with its state (integral, last error and time).

    Args:
        gains: The gains.
        controlled: The twist axes the law commands (others are zero); see :data:`TWIST_AXES`.
    """

    gains: IbvsGains = field(default_factory=IbvsGains)
    controlled: tuple[str, ...] = TOP_DOWN_AXES
    _integral: FloatArray | None = field(default=None, init=False, repr=False)
    _last: tuple[float, FloatArray] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the axis names."""
        unknown = [a for a in self.controlled if a not in TWIST_AXES]
        if unknown or not self.controlled:
            raise TrocarError(
                f"IBVS controlled axes {self.controlled} invalid; allowed: {', '.join(TWIST_AXES)}"
            )
        self._columns = [TWIST_AXES.index(a) for a in self.controlled]

    def reset(self) -> None:
        """Forget the integral and the last error."""
        self._integral = None
        self._last = None

    def twist(
        self, t: float, uv: npt.ArrayLike, uv_goal: npt.ArrayLike, Z: npt.ArrayLike, K: FloatArray
    ) -> FloatArray:
        """The camera twist (6,) ``(v_C [m/s], w_C [rad/s])`` in C for points seen at time ``t``.

        Args:
            t: Time of the image [s].
            uv: The points seen (N, 2) [px].
            uv_goal: Where they should be (N, 2) [px], in the same order.
            Z: Their depths in the camera (N,) [m].
            K: Camera intrinsics (3, 3) [px].
        """
        s, goal = normalised(uv, K), normalised(uv_goal, K)
        if s.shape != goal.shape:
            raise ShapeError(f"points {s.shape} and goals {goal.shape} differ in shape")
        L = interaction_matrix(s, Z)[:, self._columns]
        e = (s - goal).reshape(-1)
        g = self.gains
        de = np.zeros_like(e)
        if self._last is not None and self._last[1].shape == e.shape and t > self._last[0]:
            de = (e - self._last[1]) / (t - self._last[0])
            dt = t - self._last[0]
        else:
            dt = 0.0
        if self._integral is None or self._integral.shape != e.shape:
            self._integral = np.zeros_like(e)
        self._integral = np.clip(self._integral + e * dt, -g.integral_max, g.integral_max)
        self._last = (t, e)
        drive = g.kp * e + g.ki * self._integral + g.kd * de
        out = np.zeros(6)
        out[self._columns] = -np.linalg.lstsq(L, drive, rcond=None)[0]
        return limit_twist(out, g.v_max, g.w_max)


def limit_twist(twist: FloatArray, v_max: float, w_max: float) -> FloatArray:
    """``twist`` (6,) scaled down uniformly so that ``|v| <= v_max`` and ``|w| <= w_max``."""
    v, w = float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))
    scale = min(1.0, v_max / v if v > 0.0 else 1.0, w_max / w if w > 0.0 else 1.0)
    return np.asarray(twist * scale, dtype=float)


def pixel_error(uv: npt.ArrayLike, uv_goal: npt.ArrayLike) -> float:
    """The largest distance [px] of a seen point from its goal."""
    d = np.asarray(uv, dtype=float) - np.asarray(uv_goal, dtype=float)
    return float(np.linalg.norm(d.reshape(-1, 2), axis=1).max())


def camera_to_joint_rates(
    twist_C: npt.ArrayLike,
    *,
    R_WC: FloatArray,
    p_WC: FloatArray,
    p_WE: FloatArray,
    J_E: FloatArray,
    damping: float = 1e-3,
) -> FloatArray:
    """Joint rates (7,) [rad/s] that move the camera (rigid on the flange) with ``twist_C``.

    Args:
        twist_C: Camera twist (6,) in C: linear [m/s] of the camera origin, then angular [rad/s].
        R_WC: Camera orientation in the world (3, 3).
        p_WC: Camera origin in the world (3,) [m].
        p_WE: Flange origin in the world (3,) [m].
        J_E: Flange Jacobian (6, 7) with rows in the world's axes (linear at the flange, angular).
        damping: Damping ``lambda`` of the least-squares inverse [-].
    """
    tw = np.asarray(twist_C, dtype=float)
    if tw.shape != (6,):
        raise ShapeError(f"twist must have shape (6,), got {tw.shape}")
    v_W, w_W = R_WC @ tw[:3], R_WC @ tw[3:]
    v_E = v_W + np.cross(w_W, p_WE - p_WC)
    J = np.asarray(J_E, dtype=float)
    A = J @ J.T + damping**2 * np.eye(6)
    return np.asarray(J.T @ np.linalg.solve(A, np.concatenate([v_E, w_W])), dtype=float)


__all__ = [
    "TOP_DOWN_AXES",
    "TWIST_AXES",
    "IbvsGains",
    "IbvsLaw",
    "camera_to_joint_rates",
    "interaction_matrix",
    "limit_twist",
    "normalised",
    "pixel_error",
]
