"""Time parameterisation of a joint-space polyline: a spline through it, timed by TOPP-RA.

**Geometry.** Each edge of the simplified polyline ``w_0 .. w_m`` [rad] is split into pieces of
at most ``max_gap`` [rad] (at least two per edge); a cubic spline ``Q(s)`` (not-a-knot) passes
through all knots, with s the cumulative chord length [rad]. On straight runs of knots the spline
is the straight line; it rounds each corner within the pieces next to it, so a smaller gap keeps
it closer to the checked edges (at the price of a tighter corner).

**Timing.** TOP-RA (``toppra``) finds the fastest progress ``s(t)`` that keeps
``|qd_j| = |Q'_j(s) sd| <= v_j`` and ``|qdd_j| = |Q''_j(s) sd^2 + Q'_j(s) sdd| <= a_j`` at its
grid points, from rest to rest (``sd = 0`` at both ends), with piecewise-constant ``sdd``
(``ParametrizeConstAccel``). Between grid points the limits can be exceeded slightly (0.5 %
measured), so the result is sampled on both sides of every grid point and inside every grid
interval and stretched uniformly in time by ``lambda >= 1`` (0.1 % beyond the measured peak):
``q(t) = Q(s(t / lambda))``, which divides velocities by lambda and accelerations by lambda^2.

Sampling returns the exact start for ``t <= 0`` and the exact goal for ``t >= duration``.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import toppra
import toppra.algorithm
import toppra.constraint

from trocar.geometry.arrays import FloatArray

# Extra time stretch on top of the one measured on the dense samples (covers what they miss).
_SAFETY = 1e-3
# Samples per TOPP-RA grid interval for the limit check.
_PER_INTERVAL = 8

logging.getLogger("toppra").setLevel(logging.ERROR)


@dataclass(frozen=True, eq=False)
class TimedPath:
    """A rest-to-rest joint trajectory along a spline through knots.

    Attributes:
        knots: The spline's knots [rad] (k, 7): the polyline's vertices and the points that
            split its edges.
        joint_speed: Speed limits it keeps [rad/s] (7,).
        joint_acceleration: Acceleration limits it keeps [rad/s^2] (7,).
        duration: Duration [s].
        stretch: The time stretch lambda applied to TOPP-RA's result (>= 1).
    """

    knots: FloatArray
    joint_speed: FloatArray
    joint_acceleration: FloatArray
    duration: float
    stretch: float = 1.0
    _timing: Any = field(default=None, repr=False)

    @property
    def start(self) -> FloatArray:
        """First configuration [rad] (7,)."""
        return np.asarray(self.knots[0], dtype=np.float64)

    @property
    def goal(self) -> FloatArray:
        """Last configuration [rad] (7,)."""
        return np.asarray(self.knots[-1], dtype=np.float64)

    def sample(self, t: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q, qd, qdd)`` at times t [s] from the start, each (n, 7); t is clamped."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        n = t.size
        if self._timing is None:
            q = np.broadcast_to(self.start, (n, 7)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        tau = np.clip(t, 0.0, self.duration) / self.stretch
        q, qd, qdd = evaluate(self._timing, tau)
        qd /= self.stretch
        qdd /= self.stretch**2
        q[t <= 0.0] = self.start
        q[t >= self.duration] = self.goal
        rest = (t <= 0.0) | (t >= self.duration)
        qd[rest] = 0.0
        return q, qd, qdd


def evaluate(timing: Any, tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(q, qd, qdd)`` (n, 7) of a TOPP-RA ``ParametrizeConstAccel`` result at times ``tau``.

    The same arithmetic as its ``__call__`` (per grid interval i from ``t_i``: ``sdd = u_i``,
    ``sd = v_i + u_i dt``, ``s = s_i + v_i dt + u_i dt^2 / 2``; ``q = Q(s)``,
    ``qd = Q'(s) sd``, ``qdd = Q''(s) sd^2 + Q'(s) sdd``), vectorised, for all three orders in
    one pass (toppra 0.6.10 loops over the times in Python, which took 25 ms per call).
    """
    ts, s0, v0, u = timing._ts, timing._ss, timing._velocities, timing._us
    index = np.clip(np.searchsorted(ts, tau, side="right") - 1, 0, len(u) - 1)
    dt = tau - ts[index]
    sdd = u[index]
    sd = v0[index] + dt * sdd
    s = s0[index] + dt * v0[index] + 0.5 * dt**2 * sdd
    path = timing._path
    d1 = np.asarray(path(s, 1), dtype=np.float64).reshape(-1, 7)
    q = np.asarray(path(s), dtype=np.float64).reshape(-1, 7)
    d2 = np.asarray(path(s, 2), dtype=np.float64).reshape(-1, 7)
    return q, d1 * sd[:, None], d2 * sd[:, None] ** 2 + d1 * sdd[:, None]


def split_edges(waypoints: FloatArray, max_gap: float) -> FloatArray:
    """Knots: every edge of the polyline cut into ``max(2, ceil(length / max_gap))`` pieces."""
    points = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        pieces = max(2, int(np.ceil(np.linalg.norm(b - a) / max_gap)))
        for k in range(1, pieces + 1):
            points.append(a + (b - a) * (k / pieces))
    knots = np.array(points, dtype=np.float64)
    knots[-1] = waypoints[-1]
    return knots


def _check_times(timing: Any, duration: float) -> FloatArray:
    """Times at which the limits are measured: both sides of every grid point, and inside.

    With constant ``sdd`` per grid interval the acceleration jumps at the grid points, so its
    peaks sit at their one-sided limits; :data:`_PER_INTERVAL` samples cover each interior.
    """
    knots = np.asarray(getattr(timing, "_ts", np.linspace(0.0, duration, 1001)), dtype=np.float64)
    fraction = np.linspace(0.0, 1.0, _PER_INTERVAL + 1)
    fraction[0], fraction[-1] = 1e-9, 1.0 - 1e-9
    inside = knots[:-1, None] + np.diff(knots)[:, None] * fraction[None, :]
    return np.clip(inside.reshape(-1), 0.0, duration)


def _dedupe(waypoints: FloatArray) -> FloatArray:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(waypoints, axis=0), axis=1) > 1e-12])
    kept = np.array(waypoints[keep], dtype=np.float64)
    kept[-1] = waypoints[-1]
    return kept


def time_parameterise(
    waypoints: npt.ArrayLike,
    *,
    joint_speed: FloatArray,
    joint_acceleration: FloatArray,
    max_gap: float,
) -> TimedPath | None:
    """Time a polyline of configurations (see the module docstring).

    Args:
        waypoints: Configurations [rad] (m, 7), m >= 1, from the start to the goal.
        joint_speed: Speed limits [rad/s] (7,).
        joint_acceleration: Acceleration limits [rad/s^2] (7,).
        max_gap: Longest joint-space distance between spline knots [rad].

    Returns:
        The timed path, or None when TOPP-RA finds no parameterisation.
    """
    w = _dedupe(np.asarray(waypoints, dtype=np.float64).reshape(-1, 7))
    v = np.asarray(joint_speed, dtype=np.float64)
    a = np.asarray(joint_acceleration, dtype=np.float64)
    if w.shape[0] == 1:
        return TimedPath(knots=w, joint_speed=v, joint_acceleration=a, duration=0.0)
    knots = split_edges(w, max_gap)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))])
    spline = toppra.SplineInterpolator(s, knots)
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
    ]
    algorithm = toppra.algorithm.TOPPRA(constraints, spline, parametrizer="ParametrizeConstAccel")
    timing = algorithm.compute_trajectory(0.0, 0.0)
    if timing is None:
        return None
    raw = float(timing.duration)
    _, qd, qdd = evaluate(timing, _check_times(timing, raw))
    qd, qdd = np.abs(qd), np.abs(qdd)
    excess = max(1.0, float(np.max(qd / v)), float(np.sqrt(np.max(qdd / a))))
    stretch = excess * (1.0 + _SAFETY)
    return TimedPath(
        knots=knots,
        joint_speed=v,
        joint_acceleration=a,
        duration=raw * stretch,
        stretch=stretch,
        _timing=timing,
    )
