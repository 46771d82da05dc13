"""The tip-path protocol: position, derivatives, unit tangent, arc length and its inverse.

A tip path is a curve ``p(s)`` of the instrument tip in the fulcrum frame {F} [m] with the
parameter ``s`` in [0, 1]. Subclasses give ``p``, ``p'``, ``p''`` and ``p'''`` (derivatives with
respect to ``s``); this base class derives everything else.

Arc length ``l(s) = integral_0^s |p'(u)| du`` [m]:

- constant-speed paths (line, circle, arc, helix) give it in closed form, ``l(s) = s L``;
- the others integrate the speed with 16-point Gauss-Legendre quadrature on a table of
  sub-intervals built once per path: the path's own breakpoints (spline knots), bisected until
  the 16-point rule on an interval and the sum of the rules on its halves differ by at most
  ``1e-13 L (b - a)``. Within a sub-interval the speed is analytic (or the interval is tiny), so
  the total error is below about ``1e-13 L`` plus rounding; ``l(s)`` for any ``s`` is the table's
  cumulative sum plus one 16-point rule on the partial sub-interval.

The inverse ``s(l)`` runs safeguarded Newton iterations ``s <- s - (l(s) - l) / |p'(s)|`` inside
the bracketing sub-interval (bisection whenever a step leaves the bracket) until
``|l(s) - l| <= max(1e-15 m, 8 eps L)`` or the bracket shrinks to a few ulps.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.rcm.paths.errors import PathParameterError

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(16)
_EPS = float(np.finfo(np.float64).eps)
# Relative tolerance of one quadrature sub-interval, per unit of s.
_QUADRATURE_RTOL = 1e-13
_MAX_LEVELS = 60
_MAX_NEWTON = 100
# Speeds below this fraction of the mean speed L count as stationary points for the tangent:
# at sqrt(eps) the rounding error of p' and the error of the limit direction balance.
_STATIONARY = math.sqrt(_EPS)


def as_parameter(s: npt.ArrayLike, name: str = "s") -> FloatArray:
    """Validate path parameters: finite floats in [0, 1], any shape.

    Raises:
        ShapeError: ``s`` is not numeric.
        NonFiniteError: ``s`` holds NaN or infinity.
        PathParameterError: a value lies outside [0, 1].
    """
    array = as_float_array(s, name, trailing=())
    if array.size and (array.min() < 0.0 or array.max() > 1.0):
        raise PathParameterError(
            f"{name} must lie in [0, 1], got values from {array.min()!r} to {array.max()!r}"
        )
    return array


def _norm(v: FloatArray) -> FloatArray:
    return np.asarray(np.linalg.norm(v, axis=-1))


class TipPath(ABC):
    """A curve ``p(s)``, ``s`` in [0, 1], of the instrument tip in the fulcrum frame {F} [m].

    {F} has its origin at the trocar point and z along the outward normal of the body surface,
    so the body interior is ``z < 0``. Every method is vectorised over ``s`` of any shape (...).
    ``position(0.0)`` and ``position(1.0)`` are the defining end points, bit for bit.
    """

    #: Short name of the path type, the ``"kind"`` entry of :meth:`describe`.
    kind: ClassVar[str]

    @abstractmethod
    def _position(self, s: FloatArray) -> FloatArray:
        """``p(s)`` [m], shape (..., 3), for validated ``s``."""

    @abstractmethod
    def _derivative(self, s: FloatArray) -> FloatArray:
        """``dp/ds`` [m], shape (..., 3)."""

    @abstractmethod
    def _second_derivative(self, s: FloatArray) -> FloatArray:
        """``d2p/ds2`` [m], shape (..., 3)."""

    @abstractmethod
    def _third_derivative(self, s: FloatArray) -> FloatArray:
        """``d3p/ds3`` [m], shape (..., 3) (one-sided from above at interior breakpoints)."""

    @abstractmethod
    def _parameters(self) -> dict[str, Any]:
        """The constructor arguments as JSON-serialisable values."""

    @abstractmethod
    def reversed(self) -> TipPath:
        """The same curve traversed backwards: ``reversed().position(s) == position(1 - s)``."""

    def _breakpoints(self) -> FloatArray:
        """Increasing parameters from 0 to 1 between which the path is analytic."""
        return np.array([0.0, 1.0])

    def _constant_speed_length(self) -> float | None:
        """The length [m] when ``|p'(s)|`` is constant, else None."""
        return None

    def describe(self) -> dict[str, Any]:
        """The path as a JSON-serialisable dict: ``{"kind": ..., <constructor arguments>}``.

        :func:`trocar.rcm.paths.path_from_description` rebuilds the path from it.
        """
        return {"kind": self.kind, **self._parameters()}

    def position(self, s: npt.ArrayLike) -> FloatArray:
        """Tip position ``p(s)`` in {F} [m], shape (..., 3) for ``s`` of shape (...)."""
        return self._position(as_parameter(s))

    def derivative(self, s: npt.ArrayLike) -> FloatArray:
        """Derivative ``dp/ds`` [m per unit s], shape (..., 3)."""
        return self._derivative(as_parameter(s))

    def second_derivative(self, s: npt.ArrayLike) -> FloatArray:
        """Second derivative ``d2p/ds2`` [m per unit s^2], shape (..., 3).

        At an interior breakpoint of a spline that is only C1 it is the limit from above.
        """
        return self._second_derivative(as_parameter(s))

    def speed(self, s: npt.ArrayLike) -> FloatArray:
        """Parametric speed ``|dp/ds|`` [m per unit s], shape (...)."""
        return _norm(self._derivative(as_parameter(s)))

    def tangent(self, s: npt.ArrayLike) -> FloatArray:
        """Unit tangent ``p'(s) / |p'(s)|`` in the direction of increasing s, shape (..., 3).

        Where the speed vanishes (an isolated stationary point, ``|p'| <= sqrt(eps) L``) the
        tangent is the one-sided limit of the unit tangent: ``sign * p''`` with the sign of
        ``p' . p''`` (the limit from above, from below at s = 1, where ``p' = 0`` exactly), or
        ``p'''`` where ``p''`` vanishes too. The path types here never have all three zero.
        """
        s = as_parameter(s)
        d = self._derivative(s)
        scale = _STATIONARY * self.length
        speed = _norm(d)
        stationary = speed <= scale
        if np.any(stationary):
            dd = self._second_derivative(s)
            along = np.einsum("...i,...i->...", d, dd)
            side = np.where(s == 1.0, -1.0, 1.0)
            sign = np.where(along > 0.0, 1.0, np.where(along < 0.0, -1.0, side))
            second = sign[..., None] * dd
            third = self._third_derivative(s)
            limit = np.where((_norm(dd) <= scale)[..., None], third, second)
            d = np.where(stationary[..., None], limit, d)
            speed = _norm(d)
        return d / speed[..., None]

    @cached_property
    def _arc_table(self) -> tuple[FloatArray, FloatArray]:
        """Sub-interval edges (m + 1,) from 0 to 1 and cumulative arc lengths (m + 1,) [m]."""
        edges = self._breakpoints()
        a, b = edges[:-1], edges[1:]
        whole = self._gauss(a, b)
        scale = float(whole.sum())
        done_a: list[FloatArray] = []
        done_v: list[FloatArray] = []
        for _ in range(_MAX_LEVELS):
            mid = 0.5 * (a + b)
            left, right = self._gauss(a, mid), self._gauss(mid, b)
            halves = left + right
            ok = (np.abs(whole - halves) <= _QUADRATURE_RTOL * scale * (b - a)) | (b - a <= 1e-14)
            done_a.append(a[ok])
            done_v.append(halves[ok])
            split = ~ok
            a, b = np.concatenate([a[split], mid[split]]), np.concatenate([mid[split], b[split]])
            whole = np.concatenate([left[split], right[split]])
            if a.size == 0:
                break
        done_a.append(a)
        done_v.append(whole)
        starts = np.concatenate(done_a)
        values = np.concatenate(done_v)
        order = np.argsort(starts)
        knots = np.append(starts[order], 1.0)
        return knots, np.concatenate([[0.0], np.cumsum(values[order])])

    def _gauss(self, a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
        """16-point Gauss-Legendre rule for ``integral_a^b |p'(u)| du`` [m], elementwise."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        half, mid = 0.5 * (b - a), 0.5 * (a + b)
        nodes = mid[..., None] + half[..., None] * _GL_NODES
        return np.asarray(half * (_norm(self._derivative(nodes)) @ _GL_WEIGHTS))

    @cached_property
    def length(self) -> float:
        """Arc length ``L = integral_0^1 |p'(s)| ds`` [m] (closed form where one exists)."""
        closed = self._constant_speed_length()
        if closed is not None:
            return closed
        return float(self._arc_table[1][-1])

    def arc_length(self, s: npt.ArrayLike) -> FloatArray:
        """Arc length ``l(s)`` from the start to ``s`` [m], shape (...); ``l(1) == length``."""
        s = as_parameter(s)
        if self._constant_speed_length() is not None:
            return s * self.length
        knots, cumulative = self._arc_table
        j = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, knots.size - 2)
        partial = cumulative[j] + self._gauss(knots[j], s)
        return np.where(s == 1.0, self.length, partial)

    def s_at_arc_length(self, distance: npt.ArrayLike) -> FloatArray:
        """Parameter ``s`` at an arc length from the start, the inverse of :meth:`arc_length`.

        Accurate to ``|l(s) - distance| <= max(1e-15 m, 8 eps L)`` plus the quadrature error
        (about 1e-13 L); ``distance = 0`` gives 0.0 and ``distance = length`` gives 1.0 exactly.
        Near a stationary point (``p' = 0``) ``l(s)`` is flat, so ``s`` itself is then only
        determined to about the square root of that accuracy.

        Args:
            distance: Arc lengths [m] in [0, length], any shape (...). Values above the length
                by at most ``1e-12 L`` (rounding) count as the length.

        Raises:
            PathParameterError: a value lies outside [0, length].
        """
        ell = as_float_array(distance, "distance", trailing=())
        total = self.length
        if ell.size and (ell.min() < 0.0 or ell.max() > total * (1.0 + 1e-12)):
            raise PathParameterError(
                f"distance must lie in [0, length = {total!r}] m, got values from {ell.min()!r} "
                f"to {ell.max()!r}"
            )
        ell = np.minimum(ell, total)
        s = ell / total if self._constant_speed_length() is not None else self._invert(ell)
        return np.asarray(np.where(ell == total, 1.0, np.where(ell == 0.0, 0.0, s)))

    def _invert(self, ell: FloatArray) -> FloatArray:
        """Safeguarded Newton solution of ``l(s) = ell`` within the table's sub-intervals."""
        knots, cumulative = self._arc_table
        j = np.clip(np.searchsorted(cumulative, ell, side="right") - 1, 0, knots.size - 2)
        start, lo, hi = knots[j], knots[j].copy(), knots[j + 1].copy()
        target = ell - cumulative[j]
        piece = cumulative[j + 1] - cumulative[j]
        fraction = np.divide(target, piece, out=np.zeros_like(target), where=piece > 0.0)
        s = lo + (hi - lo) * np.clip(fraction, 0.0, 1.0)
        tolerance = max(1e-15, 8.0 * _EPS * self.length)
        for _ in range(_MAX_NEWTON):
            error = self._gauss(start, s) - target
            active = (np.abs(error) > tolerance) & (hi - lo > 4.0 * _EPS)
            if not np.any(active):
                break
            lo = np.where(error < 0.0, s, lo)
            hi = np.where(error > 0.0, s, hi)
            speed = _norm(self._derivative(s))
            step = np.divide(error, speed, out=np.full_like(error, np.inf), where=speed > 0.0)
            newton = s - step
            inside = (newton > lo) & (newton < hi)
            s = np.where(active, np.where(inside, newton, 0.5 * (lo + hi)), s)
        return np.asarray(s)

    def sample_by_arc_length(self, n: int) -> FloatArray:
        """``n`` parameters with evenly spaced arc length, the first 0.0 and the last 1.0.

        Args:
            n: Number of samples, at least 2.

        Returns:
            ``s_k`` with ``l(s_k) = k L / (n - 1)``, shape (n,).

        Raises:
            PathParameterError: ``n`` is not an integer >= 2.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise PathParameterError(f"n must be an integer >= 2, got {n!r}")
        if self._constant_speed_length() is not None:
            return np.linspace(0.0, 1.0, int(n))
        s = self.s_at_arc_length(np.linspace(0.0, self.length, int(n)))
        s[0], s[-1] = 0.0, 1.0
        return s
