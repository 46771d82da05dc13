"""The straight tip line of the paper: ``p(s) = (1 - s) p1 + s p2``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.errors import PathParameterError, as_point, as_positive, as_unit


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
        object.__setattr__(self, "p1", as_point(p1, "p1"))
        object.__setattr__(self, "p2", as_point(p2, "p2"))
        if np.array_equal(self.p1, self.p2):
            raise PathParameterError(
                f"a line needs distinct end points (zero length): p1 = p2 = {self.p1.tolist()}"
            )

    @classmethod
    def from_direction(cls, start: npt.ArrayLike, direction: npt.ArrayLike, length: float) -> Line:
        """The line from ``start`` [m] along ``direction`` (any nonzero norm) for ``length`` [m]."""
        unit = as_unit(direction, "direction")
        return cls(start, as_point(start, "start") + as_positive(length, "length", "m") * unit)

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
