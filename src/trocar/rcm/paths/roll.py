"""Tool roll along a tip path: the spin of the instrument about its shaft as a function of s."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.rcm.paths.base import as_parameter
from trocar.rcm.paths.errors import PathParameterError, as_scalar

RollKind = Literal["constant", "linear", "piecewise_linear"]


@dataclass(frozen=True)
class RollProfile:
    """Piecewise-linear roll angle ``roll(s)`` [rad] through knots ``(s_k, roll_k)``.

    The knots run from s = 0 to s = 1, strictly increasing; between them the roll is
    interpolated linearly. Angles are not wrapped: a profile from 0 to 4 pi turns the tool
    twice. The default is a constant roll of 0.

    Attributes:
        s_knots: Knot parameters, ``(0.0, ..., 1.0)``, strictly increasing, at least 2.
        rolls: Roll angle at each knot [rad].
    """

    s_knots: tuple[float, ...] = (0.0, 1.0)
    rolls: tuple[float, ...] = (0.0, 0.0)

    def __post_init__(self) -> None:
        """Validate the knots.

        Raises:
            PathParameterError: fewer than 2 knots, lengths differ, knots not strictly
                increasing from exactly 0 to exactly 1.
            NonFiniteError: a value is NaN or infinite.
        """
        s = tuple(as_scalar(v, "s_knots") for v in self.s_knots)
        rolls = tuple(as_scalar(v, "rolls") for v in self.rolls)
        if len(s) < 2 or len(s) != len(rolls):
            raise PathParameterError(
                "a roll profile needs at least 2 knots and one roll per knot, got "
                f"{len(s)} s_knots and {len(rolls)} rolls"
            )
        if s[0] != 0.0 or s[-1] != 1.0 or any(b <= a for a, b in pairwise(s)):
            raise PathParameterError(
                f"s_knots must increase strictly from 0.0 to 1.0, got {list(s)}"
            )
        object.__setattr__(self, "s_knots", s)
        object.__setattr__(self, "rolls", rolls)

    @classmethod
    def constant(cls, roll: float = 0.0) -> RollProfile:
        """The same roll [rad] along the whole path."""
        return cls((0.0, 1.0), (roll, roll))

    @classmethod
    def linear(cls, roll0: float, roll1: float) -> RollProfile:
        """Roll [rad] changing linearly from ``roll0`` at s = 0 to ``roll1`` at s = 1."""
        return cls((0.0, 1.0), (roll0, roll1))

    @classmethod
    def piecewise(cls, s_knots: npt.ArrayLike, rolls: npt.ArrayLike) -> RollProfile:
        """Piecewise-linear roll through ``(s_k, roll_k)`` (see the class docstring)."""
        s = as_float_array(s_knots, "s_knots", trailing=()).ravel()
        r = as_float_array(rolls, "rolls", trailing=()).ravel()
        return cls(tuple(float(v) for v in s), tuple(float(v) for v in r))

    @property
    def kind(self) -> RollKind:
        """``"constant"``, ``"linear"`` (two knots) or ``"piecewise_linear"``."""
        if len(set(self.rolls)) == 1:
            return "constant"
        return "linear" if len(self.rolls) == 2 else "piecewise_linear"

    def roll(self, s: npt.ArrayLike) -> FloatArray:
        """Roll angle [rad] at ``s`` in [0, 1], shape (...)."""
        return np.asarray(np.interp(as_parameter(s), self.s_knots, self.rolls))

    def rate(self, s: npt.ArrayLike) -> FloatArray:
        """``d roll / ds`` [rad per unit s], shape (...); at a knot the slope to its right.

        (At s = 1 the slope of the last piece.)
        """
        s = as_parameter(s)
        knots = np.asarray(self.s_knots)
        slopes = np.diff(self.rolls) / np.diff(knots)
        piece = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, slopes.size - 1)
        return np.asarray(slopes[piece])

    def reversed(self) -> RollProfile:
        """The profile for the reversed path: ``reversed().roll(s) == roll(1 - s)``."""
        s = tuple(1.0 - v for v in reversed(self.s_knots))
        return RollProfile(s, tuple(reversed(self.rolls)))

    def describe(self) -> dict[str, Any]:
        """JSON-serialisable description: kind, s_knots and rolls [rad]."""
        return {"kind": self.kind, "s_knots": list(self.s_knots), "rolls": list(self.rolls)}
