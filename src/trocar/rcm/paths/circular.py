"""Circle, arc and helix: constant-speed tip paths about an axis (the paper).

They share one parameterisation about an axis through ``center`` along the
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

from trocar.geometry.arrays import FloatArray, frozen
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.errors import PathParameterError, as_point, as_positive, as_scalar
from trocar.rcm.paths.plane import plane_basis

_TAU = 2.0 * math.pi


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
        object.__setattr__(self, "center", as_point(center, "center"))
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

    the paper's arc (phase phi0, ``s_ref`` in [0, phi / 2 pi]) is ``sweep = phi``,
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

    the paper's helix ``z = z0 +- beta s_ref``, ``s_ref`` in [0, tau], is ``turns = tau``,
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
