"""Polynomial tip paths: cubic Hermite spline, cubic Bezier, clamped cubic B-spline.

Their arc length has no closed form; :class:`~trocar.rcm.paths.base.TipPath` integrates it
numerically, split at the knots.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import BSpline as _ScipyBSpline

from trocar.geometry.arrays import FloatArray, as_float_array, frozen
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.errors import PathParameterError, as_point

# Hermite basis h00, h10, h01, h11 (weights of P_i, m_i, P_i+1, m_i+1) and its derivatives,
# as power-series coefficients in u (rows: basis function, columns: u^0 .. u^3).
_HERMITE = np.array(
    [[1.0, 0.0, -3.0, 2.0], [0.0, 1.0, -2.0, 1.0], [0.0, 0.0, 3.0, -2.0], [0.0, 0.0, -1.0, 1.0]]
)


def _points(value: npt.ArrayLike, name: str, minimum: int) -> FloatArray:
    array = as_float_array(value, name, trailing=(3,))
    if array.ndim != 2 or array.shape[0] < minimum:
        raise PathParameterError(
            f"{name} must have shape (N, 3) with N >= {minimum}, got shape {array.shape}"
        )
    return frozen(array)


def _hermite_weights(u: FloatArray, order: int) -> FloatArray:
    """Weights (..., 4) of (P_i, m_i, P_i+1, m_i+1) in ``d^order p / du^order``."""
    if order == 0:
        # The expanded form gives exactly (1, 0, 0, 0) at u = 0 and (0, 0, 1, 0) at u = 1.
        u2, u3 = u * u, u * u * u
        return np.stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, 3 * u2 - 2 * u3, u3 - u2], -1)
    coefficients = _HERMITE
    for _ in range(order):
        coefficients = coefficients[:, 1:] * np.arange(1.0, coefficients.shape[1])
    return np.asarray(u[..., None] ** np.arange(coefficients.shape[1]) @ coefficients.T)


@dataclass(frozen=True, init=False, eq=False)
class HermiteSpline(TipPath):
    """Piecewise cubic Hermite spline through N >= 2 points with given tangents [m].

    Segment i (i = 0 .. N-2) runs over ``s`` in [i / (N-1), (i+1) / (N-1)] with the local
    parameter ``u = (N-1) s - i`` in [0, 1]:

        p(u) = h00(u) P_i + h10(u) m_i + h01(u) P_i+1 + h11(u) m_i+1,
        h00 = 2u^3 - 3u^2 + 1, h10 = u^3 - 2u^2 + u, h01 = -2u^3 + 3u^2, h11 = u^3 - u^2,

    so ``p = P_i`` and ``dp/du = m_i`` at every knot: the tangents are derivatives per segment
    (``dp/du`` [m]; ``dp/ds = (N-1) m_i``). The spline is C1 (C2 only for matching data).
    """

    kind = "hermite"
    points: FloatArray
    tangents: FloatArray

    def __init__(self, points: npt.ArrayLike, tangents: npt.ArrayLike) -> None:
        """Build the spline.

        Args:
            points: Knot points P_i [m], shape (N, 3), N >= 2.
            tangents: Derivatives ``m_i = dp/du`` at the knots [m], shape (N, 3).

        Raises:
            PathParameterError: fewer than 2 points, shapes differ, or a segment has zero
                length (``P_i = P_i+1`` and ``m_i = m_i+1 = 0``).
            ShapeError, NonFiniteError: malformed or non-finite input.
        """
        object.__setattr__(self, "points", _points(points, "points", 2))
        object.__setattr__(self, "tangents", _points(tangents, "tangents", 1))
        if self.tangents.shape != self.points.shape:
            raise PathParameterError(
                f"tangents must have the shape of points {self.points.shape}, "
                f"got {self.tangents.shape}"
            )
        still = np.all(self.points[1:] == self.points[:-1], axis=1) & np.all(
            (self.tangents[1:] == 0.0) & (self.tangents[:-1] == 0.0), axis=1
        )
        if np.any(still):
            i = int(np.argmax(still))
            raise PathParameterError(
                f"Hermite segment {i} has zero length: points {i} and {i + 1} coincide and "
                "both tangents are zero"
            )

    @property
    def segments(self) -> int:
        """Number of cubic segments, N - 1."""
        return int(self.points.shape[0] - 1)

    def _evaluate(self, s: FloatArray, order: int) -> FloatArray:
        n = self.segments
        x = s * n
        i = np.clip(np.floor(x).astype(np.intp), 0, n - 1)
        w = _hermite_weights(x - i, order)
        data = np.stack(
            [self.points[i], self.tangents[i], self.points[i + 1], self.tangents[i + 1]]
        )
        return np.asarray(np.einsum("...k,k...j->...j", w, data) * float(n) ** order)

    def _position(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 0)

    def _derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 1)

    def _second_derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 2)

    def _third_derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 3)

    def _breakpoints(self) -> FloatArray:
        return np.arange(self.segments + 1) / self.segments

    def _parameters(self) -> dict[str, Any]:
        return {"points": self.points.tolist(), "tangents": self.tangents.tolist()}

    def reversed(self) -> HermiteSpline:
        """The spline through the points in reverse order with negated tangents."""
        return HermiteSpline(self.points[::-1], -self.tangents[::-1])


@dataclass(frozen=True, init=False, eq=False)
class Bezier(TipPath):
    """Cubic Bezier curve (the paper) [m].

    ``C(s) = (1-s)^3 P0 + 3 (1-s)^2 s P1 + 3 (1-s) s^2 P2 + s^3 P3``, so ``C(0) = P0``,
    ``C(1) = P3``, ``C'(0) = 3 (P1 - P0)``, ``C'(1) = 3 (P3 - P2)``.
    """

    kind = "bezier"
    control_points: FloatArray

    def __init__(
        self, P0: npt.ArrayLike, P1: npt.ArrayLike, P2: npt.ArrayLike, P3: npt.ArrayLike
    ) -> None:
        """Build the curve from its control points, each shape (3,) [m].

        Raises:
            PathParameterError: all four control points coincide (zero length).
            ShapeError, NonFiniteError: malformed or non-finite input.
        """
        rows = [as_point(p, f"P{k}") for k, p in enumerate((P0, P1, P2, P3))]
        object.__setattr__(self, "control_points", frozen(np.stack(rows)))
        if np.all(self.control_points == self.control_points[0]):
            raise PathParameterError(
                "Bezier control points P0..P3 all coincide (zero length): "
                f"{self.control_points[0].tolist()}"
            )

    def _position(self, s: FloatArray) -> FloatArray:
        t = (1.0 - s)[..., None]
        u = s[..., None]
        P0, P1, P2, P3 = self.control_points
        return np.asarray(
            t * t * t * P0 + 3.0 * t * t * u * P1 + 3.0 * t * u * u * P2 + u * u * u * P3
        )

    def _derivative(self, s: FloatArray) -> FloatArray:
        t, u = (1.0 - s)[..., None], s[..., None]
        D = np.diff(self.control_points, axis=0)
        return np.asarray(3.0 * (t * t * D[0] + 2.0 * t * u * D[1] + u * u * D[2]))

    def _second_derivative(self, s: FloatArray) -> FloatArray:
        t, u = (1.0 - s)[..., None], s[..., None]
        D2 = np.diff(self.control_points, n=2, axis=0)
        return np.asarray(6.0 * (t * D2[0] + u * D2[1]))

    def _third_derivative(self, s: FloatArray) -> FloatArray:
        D3 = np.diff(self.control_points, n=3, axis=0)[0]
        return np.broadcast_to(6.0 * D3, (*s.shape, 3)).copy()

    def _parameters(self) -> dict[str, Any]:
        return {f"P{k}": p.tolist() for k, p in enumerate(self.control_points)}

    def reversed(self) -> Bezier:
        """The curve with the control points in reverse order."""
        return Bezier(*self.control_points[::-1])


@dataclass(frozen=True, init=False, eq=False)
class BSpline(TipPath):
    """Clamped (open uniform) cubic B-spline ``p(s) = sum_j N_j,3(s) Q_j`` [m].

    With n >= 4 control points Q_j the knot vector is
    ``(0, 0, 0, 0, 1/(n-3), 2/(n-3), ..., (n-4)/(n-3), 1, 1, 1, 1)``: n - 3 segments of equal
    parameter width, C2 at the interior knots, ``p(0) = Q_0``, ``p(1) = Q_n-1``, and
    ``p'(0) = 3 (n-3) (Q_1 - Q_0)``. Evaluated by de Boor's algorithm (scipy).
    """

    kind = "bspline"
    control_points: FloatArray

    def __init__(self, control_points: npt.ArrayLike) -> None:
        """Build the spline from control points Q_j [m], shape (n, 3), n >= 4.

        Raises:
            PathParameterError: fewer than 4 control points, or 4 consecutive ones coincide
                (a segment of zero length).
            ShapeError, NonFiniteError: malformed or non-finite input.
        """
        object.__setattr__(self, "control_points", _points(control_points, "control_points", 4))
        Q = self.control_points
        equal = np.all(Q[1:] == Q[:-1], axis=1)
        still = equal[:-2] & equal[1:-1] & equal[2:]
        if np.any(still):
            j = int(np.argmax(still))
            raise PathParameterError(
                f"B-spline control points {j}..{j + 3} coincide: segment {j} has zero length"
            )

    @property
    def knots(self) -> FloatArray:
        """The clamped uniform knot vector, shape (n + 4,)."""
        segments = self.control_points.shape[0] - 3
        inner = np.arange(1, segments) / segments
        return np.concatenate([np.zeros(4), inner, np.ones(4)])

    @cached_property
    def _splines(self) -> tuple[Any, ...]:
        spline = _ScipyBSpline(self.knots, self.control_points, 3, extrapolate=False)
        return (spline, spline.derivative(1), spline.derivative(2), spline.derivative(3))

    def _evaluate(self, s: FloatArray, order: int) -> FloatArray:
        return np.asarray(self._splines[order](s), dtype=np.float64)

    def _position(self, s: FloatArray) -> FloatArray:
        p = self._evaluate(s, 0)
        ends = np.where((s == 1.0)[..., None], self.control_points[-1], self.control_points[0])
        return np.where(((s == 0.0) | (s == 1.0))[..., None], ends, p)

    def _derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 1)

    def _second_derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 2)

    def _third_derivative(self, s: FloatArray) -> FloatArray:
        return self._evaluate(s, 3)

    def _breakpoints(self) -> FloatArray:
        return np.asarray(np.unique(self.knots))

    def _parameters(self) -> dict[str, Any]:
        return {"control_points": self.control_points.tolist()}

    def reversed(self) -> BSpline:
        """The spline with the control points in reverse order (the knots are symmetric)."""
        return BSpline(self.control_points[::-1])
