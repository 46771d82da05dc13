"""Constant-speed tip paths with closed forms: line, circle, arc and helix (REFERENCE section 4).

Circle, arc and helix share one parameterisation about an axis through ``center`` along the
unit ``normal`` n, with the right-handed orthonormal basis (e1, e2, n) of :func:`plane_basis`:

    p(s) = c + r (cos theta(s) e1 + sin theta(s) e2) + h s n,   theta(s) = phase + w s,

where the angular span w [rad] and the axial advance h [m] are ``2 pi, 0`` (circle),
``sweep, 0`` (arc) and ``2 pi turns, pitch * turns`` (helix). The speed ``|p'| = hypot(r w, h)``
is constant, so the length is ``L = hypot(r w, h)`` and ``l(s) = s L`` exactly.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array, frozen
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.errors import PathParameterError, as_positive, as_scalar

_TAU = 2.0 * math.pi
# Above this |n . x_F| the default e1 comes from y_F instead (normal within 0.08 deg of x_F).
_X_PARALLEL = 1.0 - 1e-6
_F_X, _F_Y = frozen([1.0, 0.0, 0.0]), frozen([0.0, 1.0, 0.0])


def _point(value: npt.ArrayLike, name: str) -> FloatArray:
    return frozen(as_float_array(value, name, trailing=(3,)).reshape(3))


def _unit(value: npt.ArrayLike, name: str) -> FloatArray:
    v = _point(value, name)
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise PathParameterError(f"{name} must be a nonzero vector, got {v.tolist()}")
    return frozen(v / norm)


def plane_basis(
    normal: npt.ArrayLike, x_axis: npt.ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Right-handed orthonormal basis (e1, e2, n) of the plane with normal ``normal``.

    ``n = normal / |normal|``. ``e1`` is the unit projection onto the plane of ``x_axis`` when
    given, else of the {F} x axis (1, 0, 0), or of the {F} y axis (0, 1, 0) when the normal lies
    within about 0.08 deg of +-x (``|n_x| > 1 - 1e-6``). ``e2 = n x e1``. So the normal
    (0, 0, 1) gives e1 = x, e2 = y (REFERENCE's circle ``(cos 2 pi s, sin 2 pi s, 0)``);
    (0, 0, -1) gives e1 = x, e2 = -y; (1, 0, 0) gives e1 = y, e2 = z.

    Args:
        normal: Plane normal, shape (3,), nonzero.
        x_axis: Direction of e1 (the angle-zero direction), shape (3,), not parallel to the
            normal (it is projected onto the plane, so it need not be orthogonal).

    Returns:
        ``(e1, e2, n)``, each shape (3,), read-only.

    Raises:
        PathParameterError: ``normal`` is zero, or ``x_axis`` is (nearly) parallel to it.
    """
    n = _unit(normal, "normal")
    if x_axis is None:
        reference = _F_Y if abs(float(n[0])) > _X_PARALLEL else _F_X
    else:
        reference = _unit(x_axis, "x_axis")
    projected = reference - float(reference @ n) * n
    size = float(np.linalg.norm(projected))
    if size < 1e-6:
        raise PathParameterError(
            f"x_axis must not be parallel to the normal, got x_axis {reference.tolist()} and "
            f"normal {n.tolist()}"
        )
    e1 = frozen(projected / size)
    return e1, frozen(np.cross(n, e1)), n


@dataclass(frozen=True, init=False, eq=False)
class Line(TipPath):
    """Straight tip line ``p(s) = (1 - s) p1 + s p2`` [m]; length ``|p2 - p1|``."""

    kind = "line"
    p1: FloatArray
    p2: FloatArray

    def __init__(self, p1: npt.ArrayLike, p2: npt.ArrayLike) -> None:
        """Build the line from ``p1`` (s = 0) to ``p2`` (s = 1), each shape (3,) [m].

        Raises:
            PathParameterError: the end points coincide (zero length).
        """
        object.__setattr__(self, "p1", _point(p1, "p1"))
        object.__setattr__(self, "p2", _point(p2, "p2"))
        if np.array_equal(self.p1, self.p2):
            raise PathParameterError(
                f"a line needs distinct end points (zero length): p1 = p2 = {self.p1.tolist()}"
            )

    @classmethod
    def from_direction(cls, start: npt.ArrayLike, direction: npt.ArrayLike, length: float) -> Line:
        """The line from ``start`` [m] along ``direction`` (any nonzero norm) for ``length`` [m]."""
        unit = _unit(direction, "direction")
        return cls(start, _point(start, "start") + as_positive(length, "length", "m") * unit)

    def _position(self, s: FloatArray) -> FloatArray:
        return (1.0 - s)[..., None] * self.p1 + s[..., None] * self.p2

    def _derivative(self, s: FloatArray) -> FloatArray:
        return np.broadcast_to(self.p2 - self.p1, (*s.shape, 3)).copy()

    def _second_derivative(self, s: FloatArray) -> FloatArray:
        return np.zeros((*s.shape, 3))

    def _third_derivative(self, s: FloatArray) -> FloatArray:
        return np.zeros((*s.shape, 3))

    def _constant_speed_length(self) -> float:
        return math.hypot(*(self.p2 - self.p1))

    def _parameters(self) -> dict[str, Any]:
        return {"p1": self.p1.tolist(), "p2": self.p2.tolist()}

    def reversed(self) -> Line:
        """The line from ``p2`` to ``p1``."""
        return Line(self.p2, self.p1)


class _Revolution(TipPath):
    """``p(s) = c + r (cos theta e1 + sin theta e2) + h s n``, ``theta = phase + w s``."""

    center: FloatArray
    radius: float
    normal: FloatArray
    x_axis: FloatArray
    phase: float

    def _init_frame(
        self,
        center: npt.ArrayLike,
        radius: float,
        normal: npt.ArrayLike,
        x_axis: npt.ArrayLike | None,
        phase: float,
    ) -> None:
        e1, _, n = plane_basis(normal, x_axis)
        object.__setattr__(self, "center", _point(center, "center"))
        object.__setattr__(self, "radius", as_positive(radius, "radius", "m"))
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "x_axis", e1)
        object.__setattr__(self, "phase", as_scalar(phase, "phase"))

    @property
    @abstractmethod
    def _span(self) -> tuple[float, float]:
        """Angular span w [rad] and axial advance h [m] over s in [0, 1]."""

    @cached_property
    def y_axis(self) -> FloatArray:
        """The basis vector ``e2 = n x e1`` (angle pi/2), shape (3,)."""
        return frozen(np.cross(self.normal, self.x_axis))

    def _angle(self, s: FloatArray) -> FloatArray:
        return np.asarray(self.phase + self._span[0] * s)

    def _radial(self, angle: FloatArray) -> tuple[FloatArray, FloatArray]:
        c, n = np.cos(angle)[..., None], np.sin(angle)[..., None]
        return c * self.x_axis + n * self.y_axis, -n * self.x_axis + c * self.y_axis

    def _position(self, s: FloatArray) -> FloatArray:
        radial, _ = self._radial(self._angle(s))
        return self.center + self.radius * radial + (self._span[1] * s)[..., None] * self.normal

    def _derivative(self, s: FloatArray) -> FloatArray:
        w, h = self._span
        _, along = self._radial(self._angle(s))
        return self.radius * w * along + h * self.normal

    def _second_derivative(self, s: FloatArray) -> FloatArray:
        w = self._span[0]
        radial, _ = self._radial(self._angle(s))
        return -self.radius * w * w * radial

    def _third_derivative(self, s: FloatArray) -> FloatArray:
        w = self._span[0]
        _, along = self._radial(self._angle(s))
        return -self.radius * w**3 * along

    def _constant_speed_length(self) -> float:
        w, h = self._span
        return math.hypot(self.radius * w, h)

    def _frame_parameters(self) -> dict[str, Any]:
        return {
            "center": self.center.tolist(),
            "radius": self.radius,
            "normal": self.normal.tolist(),
            "x_axis": self.x_axis.tolist(),
            "phase": self.phase,
        }


@dataclass(frozen=True, init=False, eq=False)
class Circle(_Revolution):
    """Full circle ``p(s) = c + r (cos(2 pi s + phase) e1 + sin(2 pi s + phase) e2)`` [m].

    (e1, e2, n) is the basis of :func:`plane_basis`; the circle runs counter-clockwise about n.
    Length ``2 pi r``. It closes bit for bit: s = 1 is evaluated as s = 0.
    """

    kind = "circle"
    center: FloatArray
    radius: float
    normal: FloatArray
    x_axis: FloatArray
    phase: float

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        *,
        normal: npt.ArrayLike = (0.0, 0.0, 1.0),
        phase: float = 0.0,
        x_axis: npt.ArrayLike | None = None,
    ) -> None:
        """Build the circle.

        Args:
            center: Centre c in {F} [m], shape (3,).
            radius: Radius r [m], > 0.
            normal: Plane normal n (normalised here), shape (3,).
            phase: Angle [rad] of the start point from e1 about n.
            x_axis: Direction of e1 (projected onto the plane); default: see :func:`plane_basis`.

        Raises:
            PathParameterError: radius <= 0, zero normal, x_axis parallel to the normal.
            NonFiniteError: a parameter is NaN or infinite.
        """
        self._init_frame(center, radius, normal, x_axis, phase)

    @property
    def _span(self) -> tuple[float, float]:
        return _TAU, 0.0

    def _angle(self, s: FloatArray) -> FloatArray:
        return np.asarray(self.phase + _TAU * np.where(s == 1.0, 0.0, s))

    def _parameters(self) -> dict[str, Any]:
        return self._frame_parameters()

    def reversed(self) -> Circle:
        """The circle traversed clockwise: normal -n, same e1, phase -phase."""
        return Circle(
            self.center, self.radius, normal=-self.normal, phase=-self.phase, x_axis=self.x_axis
        )


@dataclass(frozen=True, init=False, eq=False)
class Arc(_Revolution):
    """Circular arc ``p(s) = c + r (cos(phase + s sweep) e1 + sin(phase + s sweep) e2)`` [m].

    REFERENCE's arc (phase phi0, ``s_ref`` in [0, phi / 2 pi]) is ``sweep = phi``,
    ``s = 2 pi s_ref / phi``. Length ``r |sweep|``.
    """

    kind = "arc"
    center: FloatArray
    radius: float
    sweep: float
    normal: FloatArray
    x_axis: FloatArray
    phase: float

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        *,
        sweep: float,
        normal: npt.ArrayLike = (0.0, 0.0, 1.0),
        phase: float = 0.0,
        x_axis: npt.ArrayLike | None = None,
    ) -> None:
        """Build the arc.

        Args:
            center: Centre c in {F} [m], shape (3,).
            radius: Radius r [m], > 0.
            sweep: Signed angle [rad] swept about n, nonzero, ``|sweep| <= 2 pi``.
            normal: Plane normal n (normalised here), shape (3,).
            phase: Angle [rad] of the start point from e1 about n.
            x_axis: Direction of e1 (projected onto the plane); default: see :func:`plane_basis`.

        Raises:
            PathParameterError: radius <= 0, sweep zero or beyond 2 pi, bad normal or x_axis.
            NonFiniteError: a parameter is NaN or infinite.
        """
        self._init_frame(center, radius, normal, x_axis, phase)
        value = as_scalar(sweep, "sweep")
        if value == 0.0 or abs(value) > _TAU:
            raise PathParameterError(
                f"sweep must be nonzero with |sweep| <= 2 pi [rad], got {value}"
            )
        object.__setattr__(self, "sweep", value)

    @property
    def _span(self) -> tuple[float, float]:
        return self.sweep, 0.0

    def _parameters(self) -> dict[str, Any]:
        return {**self._frame_parameters(), "sweep": self.sweep}

    def reversed(self) -> Arc:
        """The arc from its end back to its start: phase + sweep, sweep -sweep."""
        return Arc(
            self.center,
            self.radius,
            sweep=-self.sweep,
            normal=self.normal,
            phase=self.phase + self.sweep,
            x_axis=self.x_axis,
        )


@dataclass(frozen=True, init=False, eq=False)
class Helix(_Revolution):
    """Circular helix about the axis through ``center`` along n [m].

    ``p(s) = c + r (cos(phase + 2 pi T s) e1 + sin(phase + 2 pi T s) e2) + P T s n`` with T the
    number of turns and P the signed pitch (advance along n per turn; P < 0 goes deeper into the
    body when n = z_F). ``center`` is the axis point of the start (s = 0), the end lies
    ``P T`` further along n. Length ``T hypot(2 pi r, P)``.

    REFERENCE's helix ``z = z0 +- beta s_ref``, ``s_ref`` in [0, tau], is ``turns = tau``,
    ``pitch = +-beta`` (beta is the advance per turn), ``s = s_ref / tau``, centre
    ``(x0, y0, z0)``; its parameter set r0 = 0.1, 3 turns, beta = 0.05 about (0, 0, -0.3) is
    ``Helix((0, 0, -0.3), 0.1, pitch=-0.05, turns=3)`` (deeper, to z = -0.45) or ``pitch=0.05``
    (shallower, to z = -0.15); see :func:`trocar.rcm.paths.reference_helix`.
    """

    kind = "helix"
    center: FloatArray
    radius: float
    pitch: float
    turns: float
    normal: FloatArray
    x_axis: FloatArray
    phase: float

    def __init__(
        self,
        center: npt.ArrayLike,
        radius: float,
        *,
        pitch: float,
        turns: float,
        normal: npt.ArrayLike = (0.0, 0.0, 1.0),
        phase: float = 0.0,
        x_axis: npt.ArrayLike | None = None,
    ) -> None:
        """Build the helix.

        Args:
            center: Axis point c of the start [m], shape (3,).
            radius: Radius r [m], > 0.
            pitch: Signed advance along n per turn [m] (0 retraces a circle ``turns`` times).
            turns: Number of turns T, > 0 (need not be an integer).
            normal: Axis direction n (normalised here), shape (3,).
            phase: Angle [rad] of the start point from e1 about n.
            x_axis: Direction of e1 (projected onto the plane); default: see :func:`plane_basis`.

        Raises:
            PathParameterError: radius or turns <= 0, bad normal or x_axis.
            NonFiniteError: a parameter is NaN or infinite.
        """
        self._init_frame(center, radius, normal, x_axis, phase)
        object.__setattr__(self, "pitch", as_scalar(pitch, "pitch"))
        object.__setattr__(self, "turns", as_positive(turns, "turns", "turns"))

    @property
    def _span(self) -> tuple[float, float]:
        return _TAU * self.turns, self.pitch * self.turns

    def _parameters(self) -> dict[str, Any]:
        return {**self._frame_parameters(), "pitch": self.pitch, "turns": self.turns}

    def reversed(self) -> Helix:
        """The helix from its end back: start axis point ``c + P T n``, axis -n, same e1."""
        return Helix(
            self.center + self.pitch * self.turns * self.normal,
            self.radius,
            pitch=self.pitch,
            turns=self.turns,
            normal=-self.normal,
            phase=-(self.phase + _TAU * self.turns),
            x_axis=self.x_axis,
        )
