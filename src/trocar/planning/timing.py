"""Time parameterisation: smooth rest-to-rest time laws under speed and acceleration limits.

A segment advances a progress variable sigma from 0 to L (the tip's travel [m] for Cartesian
motions, a normalised joint-space coordinate in [0, 1] for joint moves). Its time law has a
cruise speed ``v`` and raised-cosine ramps of duration ``T_r`` at both ends:

    sigma_dot(t) = v (1 - cos(pi t / T_r)) / 2   for 0 <= t <= T_r,

so velocity and acceleration are continuous and zero at the start and the stop (smooth start and
stop), the peak acceleration is ``pi v / (2 T_r)``, each ramp covers ``v T_r / 2`` and the whole
segment lasts ``T = T_r + L / v``. When L is too short for cruising, v drops to
``sqrt(2 a L / pi)``.

The joint trajectory is ``q(t) = Q(sigma(t))`` for a path interpolant Q, with
``qdot = Q'(sigma) sigma_dot`` and ``qddot = Q''(sigma) sigma_dot^2 + Q'(sigma) sigma_ddot``.
:func:`fit_time_law` picks v and the ramp so that, for the given Q, every joint stays within its
speed and acceleration limits and the progress within its own speed and acceleration limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray


class TimingError(TrocarError, ValueError):
    """Limits given to the time parameterisation are not positive."""


@dataclass(frozen=True, slots=True)
class TimeLaw:
    """A rest-to-rest time law ``sigma(t)`` with raised-cosine ramps.

    Attributes:
        length: Total progress L (>= 0).
        speed: Cruise speed v (> 0 unless L = 0).
        ramp_time: Duration of each ramp ``T_r`` [s].
    """

    length: float
    speed: float
    ramp_time: float

    @classmethod
    def fit(cls, length: float, speed: float, acceleration: float) -> TimeLaw:
        """The fastest law of this shape with cruise speed <= speed, peak accel <= acceleration."""
        if speed <= 0.0 or acceleration <= 0.0:
            raise TimingError(
                f"speed and acceleration limits must be positive, got {speed}, {acceleration}"
            )
        if length <= 0.0:
            return cls(length=0.0, speed=speed, ramp_time=0.0)
        v = min(speed, float(np.sqrt(2.0 * acceleration * length / np.pi)))
        return cls(length=length, speed=v, ramp_time=np.pi * v / (2.0 * acceleration))

    @property
    def duration(self) -> float:
        """Total duration ``T_r + L / v`` [s]."""
        return 0.0 if self.length == 0.0 else self.ramp_time + self.length / self.speed

    @property
    def peak_acceleration(self) -> float:
        """Largest ``|sigma_ddot|``."""
        return 0.0 if self.ramp_time == 0.0 else np.pi * self.speed / (2.0 * self.ramp_time)

    def evaluate(self, t: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(sigma, sigma_dot, sigma_ddot)`` at times t [s] (clamped to [0, duration])."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration)
        if self.length == 0.0:
            zero = np.zeros_like(t)
            return zero, zero.copy(), zero.copy()
        v, tr, total = self.speed, self.ramp_time, self.duration
        w = np.pi / tr

        def ramp(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            pos = 0.5 * v * (tau - np.sin(w * tau) / w)
            return pos, 0.5 * v * (1.0 - np.cos(w * tau)), 0.5 * v * w * np.sin(w * tau)

        # fit() guarantees L >= v T_r, so the ramps never overlap (they touch when L = v T_r).
        up = ramp(np.minimum(t, tr))
        down = ramp(np.maximum(total - t, 0.0) * (t > total - tr))
        in_up = t < tr
        in_down = t > total - tr
        sigma = np.where(in_up, up[0], np.where(in_down, self.length - down[0], v * (t - tr / 2)))
        rate = np.where(in_up, up[1], np.where(in_down, down[1], v))
        accel = np.where(in_up, up[2], np.where(in_down, -down[2], 0.0))
        return sigma, rate, accel


def fit_time_law(
    length: float,
    first: FloatArray,
    second: FloatArray,
    *,
    progress_speed: float,
    progress_acceleration: float,
    joint_speed: FloatArray,
    joint_acceleration: FloatArray,
) -> TimeLaw:
    """The fastest :class:`TimeLaw` for a path that keeps every limit.

    Args:
        length: Progress L of the segment.
        first: ``dQ/dsigma`` sampled densely along the path, (N, 7).
        second: ``d2Q/dsigma2`` at the same samples, (N, 7).
        progress_speed: Limit of ``sigma_dot`` (for example the tip speed [m/s]).
        progress_acceleration: Limit of ``sigma_ddot``.
        joint_speed: Joint speed limits [rad/s], (7,).
        joint_acceleration: Joint acceleration limits [rad/s^2], (7,).

    Returns:
        The law. Joint speed needs ``|Q'| v <= qd_max``; joint acceleration is bounded by
        ``|Q''| v^2 + |Q'| a``, and v and a are scaled down together until it fits.
    """
    d1 = np.abs(first).max(axis=0)
    d2 = np.abs(second).max(axis=0)
    v = min(progress_speed, float(np.min(joint_speed / np.maximum(d1, 1e-300))))
    a = min(progress_acceleration, float(np.min(joint_acceleration / np.maximum(d1, 1e-300))))
    for _ in range(60):
        law = TimeLaw.fit(length, v, a)
        need = d2 * law.speed**2 + d1 * law.peak_acceleration
        excess = float(np.max(need / joint_acceleration))
        if excess <= 1.0 + 1e-12:
            return law
        v /= np.sqrt(excess) * 1.01
        a /= excess * 1.01
    return TimeLaw.fit(length, v, a)
