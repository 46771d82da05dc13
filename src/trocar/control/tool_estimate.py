"""The RCM loop's estimate of the tool in the hand, ``X_ET^``, from a tracker and the arm's joints.

The planner assumes a tool-in-hand transform ``X_ET``; a compliant grasp keeps changing it (the
instrument creeps and turns between the fingers). At every outer update the RCM loop measures it
from the tracker's tool pose ``X_WT`` and the joints ``q_m`` measured when the tracker measured
(the arm's own kinematics, known at 1 kHz and without the tracker's latency),

    X_ET,m = (X_WB fk(q_m))^-1 X_WT,

and :class:`ToolEstimate` tracks it with a rate-limited alpha-beta filter (position and rate, so
that a grasp creeping at a steady rate is followed without lag): per update of period ``T``, with
the prediction ``X_ET^- = X_ET^ exp(v T)`` and the residual ``r = log(X_ET^-^-1 X_ET,m)`` (the tip
position in E and the rotation vector in T, taken separately),

    X_ET^ <- X_ET^ exp(clamp(v T + a r)),   v <- clamp(v + b r / T),
    a = 1 - p^2,   b = (1 - p)^2,   p = exp(-w T),

a double pole at ``p`` (``w``: the bandwidth [rad/s]); the clamps are ``rate = (tip speed [m/s],
angular speed [rad/s])`` on the rate and on each update's step. ``filter = "first_order"`` keeps
no rate (``a = 1 - p``, ``b = 0``: a single pole, about 2.5 times less of a noisy tracker's
variance for the same bandwidth, ``w T / 2`` against ``1.25 w T`` per sample, and a lag ``c / w``
behind a creep of rate ``c``).

**Noise-adaptive bandwidth** (``noise_floor``). A perfect tracker is best followed at the full
bandwidth (a compliant grasp wobbles); a noisy one passes its noise through the estimate in
proportion to the bandwidth. The estimate therefore measures the tracker's noise from the second
differences of the measurements, ``d = m_k - 2 m_{k-1} + m_{k-2}`` (the position of the tracked
frame in E, and for the rotation the difference of the two rotation vectors between neighbours):
white noise of variance ``s^2`` per axis gives ``E|d_i|^2 = 18 s^2`` over the three axes of a part,
while a grasp that holds or creeps at a steady rate gives none, whatever the filter does. Per part
(position, rotation), a running mean over the first updates and then an exponential one over
``noise_time_s``,

    s_i^2 <- s_i^2 + beta_k (min(|d_i|^2 / 18, 9 max(s_i, floor_i)^2) - s_i^2),
    beta_k = max(1 / k, T / noise_time_s),

where the bound (three standard deviations, or the floor's; none on the first change) keeps a
single jump of the grasp from being taken for noise. The first two measurements only start the
differences (the estimate stays at the prior; the trusts below stay 1 until the first difference
is measured), so that a noisy tracker's first samples do not pass at the full bandwidth. The
*trusts* of the parts are

    f_p = min(1, floor_p / s_p),   f_r = min(1, floor_r / s_r):

1 (the full bandwidth, the plain filter) below the floor; above it they weight the tracked
against the kinematic RCM error in the RCM loop, and without a creep rate (``creep = None``) they
set the bandwidth ``w f_i`` (the steady-state gain of a Kalman filter of a random walk in white
noise, ``K ~ sqrt(q / r)``: a bandwidth inversely proportional to the noise's standard
deviation). A part whose trust is below 1 runs first order without a rate
(``v = 0``): it passes 2.5 times less of the noise's variance than the alpha-beta filter at the
same bandwidth (measured on rp3b with the 0.25 mm / 0.1 deg tracker, 5 seeds: pivoting RCM mean
47 um against 54 um), at the bandwidth that is best against the grasp's creep (``creep``).

**Creep-optimal bandwidth.** A first-order filter of bandwidth ``w_i`` (``a = 1 - exp(-w_i T)``)
lags a part creeping at the rate ``c`` per axis by ``(1 - a) c T / a ~ c / w_i`` and passes
``a / (2 - a) s^2 ~ s^2 w_i T / 2`` of white noise of ``s^2`` per axis; their sum is smallest at

    w_i = (4 c_i^2 / (s_i^2 T))^(1/3)   (capped at w),

where the lag squared is half the noise's variance. ``s_i`` is the measured noise above, ``c_i``
the grasp's creep rate (:data:`CREEP`). The creep was measured on rp3b (the bench's grasp offset,
seeds 0-4, 0.25 mm / 0.1 deg tracker at 60 Hz) from the true tool in the hand during pivoting:
the tracked frame's position across the shaft moves ``sqrt(E|dx(tau)|^2 / 2) / tau`` = 1.2-1.4e-5
m/s per axis over tau = 1 s (1.1-1.3e-5 over 0.3 and 3 s: a drift that keeps its rate for seconds,
not a random walk), the shaft's direction 1.2-1.5e-5 rad/s. That tracker's 0.25 mm and 1.75 mrad
give ``w = 0.84`` and ``0.25 rad/s`` (the floor over the noise gave 0.38 and 0.37 rad/s): the
position, which creeps faster and is measured better, follows the grasp faster, the rotation,
whose noise the 0.3 m from M to the trocar point makes the larger one there, is averaged longer.
Measured on rp3b, seeds 0-4: pivoting RCM mean 47.0, 42.0, 38.8, 50.9, 47.9 um (45.3 over the
seeds) against 52.9, 44.3, 38.4, 51.6, 51.2 (47.7) at ``w f``. What remains is the estimate's own
error at the trocar point (seed 0: 46.8 of the 47.0 um, half from the position, half from the
rotation times the lever arm); the arm's response to the estimate's steps adds about 5 um across
it, the tracker's 20 ms latency nothing that shows (0.3 um of creep). Against the creep, the
noise-free joint sensors know one more thing: 80 % of the creep follows the direction of gravity
in the hand (the instrument sags in the compliant grasp; a fit ``const + C g_E`` leaves 8.5 of
42 um), but learned online from this tracker (a Kalman filter of ``const`` and ``C``) it gave
no gain in an offline replay of the measured grasp (45.7 against 46.3 um over 6 noise draws;
35.6 um with ``C`` known).

The filter runs on the tracked frame M (``X_EM = X_ET X_TM``),
whose position and rotation the tracker measures with independent noise (its rotation noise turns
the frame about its own origin, and would move a tip 0.4 m away by 0.4 m times it), so that each
part can have its own bandwidth. A tracker whose residuals stay below the floor (a perfect
one: what remains is the grasp's own wobble between updates) gives ``f = 1`` at every update and
the estimate is the plain filter above, operation for operation.

Residuals of a perfect tracker on rp3b (the grasp's wobble between 100 Hz updates) and the noise of
an optical tracker (0.25 mm, 0.1 deg: about 0.6 mm at the tip) lie orders of magnitude apart; the
default floor (:data:`NOISE_FLOOR`) sits between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry import single
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.so3 import rotation_vector

#: Default noise floor of the adaptive bandwidth: (tip position [m], rotation [rad]) per axis.
NOISE_FLOOR = (1.2e-5, 8e-5)
#: Default creep rate of the grasp per axis: (tracked frame's position [m/s], rotation [rad/s]),
#: measured on rp3b during pivoting (see the module docstring).
CREEP = (1.2e-5, 1.4e-5)


@dataclass(frozen=True, slots=True)
class ToolEstimateOptions:
    """How the tool-in-hand estimate filters its measurements (see the module docstring).

    Attributes:
        bandwidth: Bandwidth ``w`` [rad/s] (>= 0; 0: the estimate stays at the prior).
        rate: Largest speed of the estimate, (tip [m/s], rotation [rad/s]) (> 0).
        filter: ``"alpha_beta"`` (position and rate) or ``"first_order"`` (position only).
        noise_floor: Noise (tip position [m], rotation [rad]) per axis up to which the full
            bandwidth is used (> 0), or None: the bandwidth is fixed.
        noise_time_s: Time constant of the noise's running estimate [s] (> 0).
        creep: The grasp's creep rate per axis, (tracked frame's position [m/s], rotation
            [rad/s]) (> 0): a part whose noise is above the floor runs at the bandwidth that
            minimises its error against a creep of that rate,
            ``min(w, (4 c^2 / (s^2 T))^(1/3))``; None: at ``w f`` (the floor over the noise).

    Raises:
        TrocarError: An option out of range (the message names it).
    """

    bandwidth: float = 8.0
    rate: tuple[float, float] = (0.01, 0.05)
    filter: Literal["alpha_beta", "first_order"] = "alpha_beta"
    noise_floor: tuple[float, float] | None = NOISE_FLOOR
    noise_time_s: float = 2.0
    creep: tuple[float, float] | None = CREEP

    def __post_init__(self) -> None:
        """Validate every option."""
        if not (np.isfinite(self.bandwidth) and self.bandwidth >= 0.0):
            raise TrocarError(f"tool_bandwidth must be a finite value >= 0, got {self.bandwidth}")
        if len(self.rate) != 2 or not all(np.isfinite(r) and r > 0.0 for r in self.rate):
            raise TrocarError(f"tool_rate must be two finite values > 0, got {self.rate}")
        if self.filter not in ("alpha_beta", "first_order"):
            raise TrocarError(
                f"tool_filter must be 'alpha_beta' or 'first_order', got {self.filter}"
            )
        floor = self.noise_floor
        if floor is not None and (
            len(floor) != 2 or not all(np.isfinite(s) and s > 0.0 for s in floor)
        ):
            raise TrocarError(
                f"tool_noise_floor must be None or two finite values > 0, got {floor}"
            )
        if not (np.isfinite(self.noise_time_s) and self.noise_time_s > 0.0):
            raise TrocarError(
                f"tool_noise_time_s must be a finite value > 0, got {self.noise_time_s}"
            )
        creep = self.creep
        if creep is not None and (
            len(creep) != 2 or not all(np.isfinite(c) and c > 0.0 for c in creep)
        ):
            raise TrocarError(f"tool_creep must be None or two finite values > 0, got {creep}")


class ToolEstimate:
    """The filtered tool-in-hand transform ``X_ET^`` and its rate (see the module docstring).

    The filter runs on the pose of the tracked (marker) frame M in E, ``X_EM = X_ET X_TM``: the
    frame whose position and rotation the tracker measures with independent noise.

    Args:
        X_ET: The prior, e.g. the planner's transform (4, 4) (tip frame, z along the shaft).
        options: The filter's options.
        period: The nominal update period ``T`` [s] (its gains are computed once).
        X_TM: The tracked frame M in the tip frame T (4, 4); default T itself.
    """

    def __init__(
        self,
        X_ET: npt.ArrayLike,
        options: ToolEstimateOptions,
        period: float,
        X_TM: npt.ArrayLike | None = None,
    ) -> None:
        """Keep the prior and start at it with zero rate."""
        X = as_float_array(X_ET, "X_ET", trailing=(4, 4)).reshape(4, 4)
        M = np.eye(4) if X_TM is None else as_float_array(X_TM, "X_TM", trailing=(4, 4))
        self.X_TM = M.reshape(4, 4)
        self._X_MT = single.inverse(self.X_TM)
        self._prior = X @ self.X_TM
        self.options = options
        self.period = float(period)
        self.bandwidth = float(options.bandwidth)
        self.rate_limits = (float(options.rate[0]), float(options.rate[1]))
        self._gains = self.coefficients(self.period)
        self.reset()

    def reset(self) -> None:
        """Back to the prior, zero rate, no noise measured."""
        self._X = self._prior.copy()
        self._v = np.zeros(6)
        self._noise2 = np.zeros(2)
        self._updates = 0
        self._trust = (1.0, 1.0)
        self._measured: list[FloatArray] = []

    @property
    def X_ET(self) -> FloatArray:
        """The estimate of the tool in the hand (4, 4)."""
        return np.asarray(self._X @ self._X_MT)

    @property
    def X_EM(self) -> FloatArray:
        """The estimate of the tracked frame in the hand (4, 4)."""
        return self._X.copy()

    @property
    def velocity(self) -> FloatArray:
        """The estimated rate (6,): M's velocity in E [m/s], then angular velocity in M [rad/s]."""
        return self._v.copy()

    @property
    def noise(self) -> FloatArray:
        """The measured residual noise per axis (2,): position [m], rotation [rad]."""
        return np.asarray(np.sqrt(self._noise2))

    @property
    def trust(self) -> tuple[float, float]:
        """The factors ``(f_p, f_r)`` in [0, 1] of the last update's bandwidths (1: full).

        1 without a noise floor, and until the first second difference is measured.
        """
        return self._trust

    def coefficients(self, T: float, bandwidth: float | None = None) -> tuple[float, float]:
        """The filter's gains ``(a, b)`` for an update period ``T`` [s] (default bandwidth)."""
        w = self.bandwidth if bandwidth is None else bandwidth
        pole = float(np.exp(-w * T))
        if self.options.filter == "first_order":
            return 1.0 - pole, 0.0
        return 1.0 - pole**2, (1.0 - pole) ** 2

    def update(self, X_ET_measured: FloatArray, T: float) -> None:
        """One update with a measured tool in hand (4, 4) taken ``T`` [s] after the last one."""
        X_EM = X_ET_measured @ self.X_TM
        hat, v = self._X, self._v
        R_pred = _exp(hat[:3, :3], v[3:] * T)
        residual = np.concatenate(
            [X_EM[:3, 3] - (hat[:3, 3] + v[:3] * T), rotation_vector(R_pred.T @ X_EM[:3, :3])]
        )
        if self.options.noise_floor is not None:
            self._measured.append(X_EM)
            if len(self._measured) < 3:
                return
            self._trust = self._measure_noise(T)
        nominal = self._gains if self.period == T else self.coefficients(T)
        step = v * T
        parts = (slice(0, 3), slice(3, 6))
        for i, (part, limit, trust) in enumerate(
            zip(parts, self.rate_limits, self._trust, strict=True)
        ):
            if trust >= 1.0:
                a, b = nominal
                step[part] = _clamp(step[part] + a * residual[part], limit * T)
                v[part] = _clamp(v[part] + b * residual[part] / T, limit)
            else:  # a noisy tracker: first order at the lowered bandwidth, no rate
                a = 1.0 - float(np.exp(-self.noisy_bandwidth(i, T) * T))
                step[part] = _clamp(a * residual[part], limit * T)
                v[part] = 0.0
        self._X = single.pose(_exp(hat[:3, :3], step[3:]), hat[:3, 3] + step[:3])

    def noisy_bandwidth(self, part: int, T: float) -> float:
        """The bandwidth [rad/s] of ``part`` (0: position, 1: rotation) above its noise floor.

        ``min(w, (4 c^2 / (s^2 T))^(1/3))`` with the part's creep rate ``c``, measured noise ``s``
        and update period ``T``; ``w f`` with its trust ``f`` without a creep rate.
        """
        creep = self.options.creep
        if creep is None:
            return self.bandwidth * self._trust[part]
        optimal = (4.0 * creep[part] ** 2 / (self._noise2[part] * T)) ** (1.0 / 3.0)
        return min(self.bandwidth, float(optimal))

    def _measure_noise(self, T: float) -> tuple[float, float]:
        """Update the noise estimate with the last three measurements; the trusts ``(f_p, f_r)``."""
        floor = self.options.noise_floor
        assert floor is not None
        older, last, new = self._measured
        self._measured = [last, new]
        self._updates += 1
        beta = max(1.0 / self._updates, min(1.0, T / self.options.noise_time_s))
        position = new[:3, 3] - 2.0 * last[:3, 3] + older[:3, 3]
        rotation = rotation_vector(last[:3, :3].T @ new[:3, :3]) - rotation_vector(
            older[:3, :3].T @ last[:3, :3]
        )
        square = np.array([position @ position, rotation @ rotation]) / 18.0
        bound = 9.0 * np.maximum(self._noise2, np.square(floor)) if self._updates > 1 else square
        self._noise2 += beta * (np.minimum(square, bound) - self._noise2)
        s_p, s_r = np.sqrt(self._noise2)
        return (
            1.0 if s_p <= floor[0] else float(floor[0] / s_p),
            1.0 if s_r <= floor[1] else float(floor[1] / s_r),
        )

    def ahead(self, dt: float) -> FloatArray:
        """``X_ET^^-1`` extrapolated with the rate over ``dt`` [s] (4, 4)."""
        if not np.any(self._v):
            return single.inverse(self.X_ET)
        hat, v = self._X, self._v
        moved = single.pose(_exp(hat[:3, :3], v[3:] * dt), hat[:3, 3] + v[:3] * dt)
        return single.inverse(moved @ self._X_MT)


def _exp(R: FloatArray, w: FloatArray) -> FloatArray:
    """``R exp([w]x)``: ``R`` turned by the rotation vector ``w`` [rad] in its own frame."""
    angle = single.norm(w)
    return R @ single.axis_angle(w / angle, angle) if angle > 0.0 else R.copy()


def _clamp(v: FloatArray, limit: float) -> FloatArray:
    """``v`` scaled down to norm ``limit`` if longer."""
    norm = single.norm(v)
    return v if norm <= limit else v * (limit / norm)


__all__ = ["CREEP", "NOISE_FLOOR", "ToolEstimate", "ToolEstimateOptions"]
