"""RCM-exact tool motions: tip positions and tool rotations in {F} along a parameter s in [0, 1].

Two kinds keep the shaft on the trocar point by construction:

- **pivot**: the tip follows a :class:`~trocar.rcm.paths.TipPath` inside the body and the shaft
  direction is ``d(s) = p(s) / |p(s)|`` (from the fulcrum toward the tip), so the shaft line
  contains the fulcrum exactly;
- **axial**: the tip moves along the port axis (insertion, retraction) with the shaft along
  ``-z_F``; the line again contains the fulcrum, inside the body or above it.

In both, the roll about the shaft follows a profile ``roll(s)`` [rad] and the tool rotation is the
pole-free :func:`~trocar.rcm.frames.tool_rotation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.rcm.frames import tool_rotation
from trocar.rcm.paths import Line, RollProfile, TipPath

# A pivot tip closer than this to the fulcrum leaves the shaft direction ill-defined [m].
MIN_PIVOT_DEPTH_M = 1e-3


class MotionError(TrocarError, ValueError):
    """A tool motion is malformed (for example a pivot tip at the fulcrum)."""


@dataclass(frozen=True)
class ToolMotion:
    """A tip path in {F} with the rule that orients the shaft through the fulcrum.

    Attributes:
        path: The tip path in {F} [m].
        kind: ``"pivot"`` (shaft direction p/|p|) or ``"axial"`` (shaft along -z_F; the path
            must lie on the port axis).
        roll: Roll about the shaft along s [rad].
        name: Label used in reports and failure messages.
    """

    path: TipPath
    kind: Literal["pivot", "axial"] = "pivot"
    roll: RollProfile = field(default_factory=RollProfile.constant)
    name: str = "pivot"

    def __post_init__(self) -> None:
        """Validate that an axial motion lies on the port axis and a pivot stays off the fulcrum."""
        s = np.linspace(0.0, 1.0, 65)
        p = self.path.position(s)
        if self.kind == "axial":
            if np.abs(p[:, :2]).max() > 1e-12:
                raise MotionError(
                    f"{self.name}: an axial motion must stay on the port axis x = y = 0"
                )
        elif np.linalg.norm(p, axis=1).min() < MIN_PIVOT_DEPTH_M:
            raise MotionError(
                f"{self.name}: the tip passes within {MIN_PIVOT_DEPTH_M * 1e3:g} mm of the fulcrum,"
                " where the shaft direction of a pivot is undefined"
            )

    @classmethod
    def axial_line(
        cls, depth_start: float, depth_end: float, *, roll: float = 0.0, name: str = "axial"
    ) -> ToolMotion:
        """Tip along the port axis from depth ``depth_start`` to ``depth_end`` [m].

        Depth is measured into the body (``p = (0, 0, -depth)``); a negative depth is above the
        port.
        """
        line = Line((0.0, 0.0, -depth_start), (0.0, 0.0, -depth_end))
        return cls(path=line, kind="axial", roll=RollProfile.constant(roll), name=name)

    def tip(self, s: npt.ArrayLike) -> FloatArray:
        """Tip positions in {F} [m], shape (..., 3)."""
        return self.path.position(s)

    def direction(self, s: npt.ArrayLike) -> FloatArray:
        """Unit shaft directions toward the tip in {F}, shape (..., 3)."""
        p = self.path.position(s)
        if self.kind == "axial":
            return np.broadcast_to(np.array([0.0, 0.0, -1.0]), p.shape).copy()
        return np.asarray(p / np.linalg.norm(p, axis=-1, keepdims=True))

    def rotation(self, s: npt.ArrayLike) -> FloatArray:
        """Tool rotations ``R_FT`` (..., 3, 3), z along the shaft toward the tip."""
        s_arr = np.asarray(s, dtype=np.float64)
        return tool_rotation(self.direction(s_arr), self.roll.roll(s_arr))

    def reversed(self) -> ToolMotion:
        """The same motion traversed backwards (``pivot_reverse``, retraction)."""
        return ToolMotion(
            path=self.path.reversed(),
            kind=self.kind,
            roll=self.roll.reversed(),
            name=f"{self.name}_reverse",
        )
