"""State validity of the free-space planner: joint limits, clearance and manipulability.

A configuration q [rad] (7,) is valid when

    Q_MIN <= q <= Q_MAX,   M(q) >= M_floor,   checker.is_valid(q, c) (clearance(q) >= c),

with Yoshikawa's manipulability ``M = sqrt(det(J J^T))`` of the flange Jacobian and ``c`` the
clearance [m]. The cheap tests run first: the limits, then M (a compiled kernel, about a
microsecond), then the collision checker. The checker is anything with the two methods of
:class:`ClearanceChecker` (``trocar.sim`` implements it on the MuJoCo scene); planning never
imports the simulator.

``q4 = 0`` (the stretched elbow) is singular whatever the other joints are, so with any positive
floor no valid path joins configurations with opposite signs of q4: :func:`elbow_sides_differ`
lets the planner say so at once instead of searching.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.differential import jacobian_into, manipulability_of
from trocar.robots import iiwa14

_Q_MIN = np.asarray(iiwa14.Q_MIN)
_Q_MAX = np.asarray(iiwa14.Q_MAX)


@runtime_checkable
class ClearanceChecker(Protocol):
    """What the planner needs from a collision checker."""

    def clearance(self, q: FloatArray) -> float:
        """Signed smallest distance of arm, hand and held instrument to the scene and to itself.

        Args:
            q: Joint positions [rad] (7,).

        Returns:
            The distance [m] (negative: penetration depth).
        """
        ...

    def is_valid(self, q: FloatArray, clearance: float) -> bool:
        """Whether ``clearance(q) >= clearance`` [m] (may stop early, without the distance)."""
        ...


@runtime_checkable
class ProximityReporter(Protocol):
    """A checker that can also name the closest pair (used in failure reasons only)."""

    def closest(self, q: FloatArray) -> object:
        """The closest pair of geometries at q (its ``str`` goes into the reason)."""
        ...


def manipulability_one(q: FloatArray, scratch: tuple[FloatArray, FloatArray]) -> float:
    """``sqrt(det(J J^T))`` of one configuration q (7,) with preallocated (J, frames) scratch."""
    J, frames = scratch
    jacobian_into(q, J, frames)
    return float(manipulability_of(J))


def new_scratch() -> tuple[FloatArray, FloatArray]:
    """Scratch arrays for :func:`manipulability_one`: J (6, 7) and the frames (8, 4, 4)."""
    return np.empty((6, 7)), np.empty((8, 4, 4))


def limit_violation(q: FloatArray) -> str:
    """``""`` when q is inside the joint limits, otherwise which joints are out and by how much."""
    out = np.flatnonzero((q < _Q_MIN) | (q > _Q_MAX))
    return "; ".join(
        f"q{j + 1} = {q[j]:.4f} rad not in [{_Q_MIN[j]:.4f}, {_Q_MAX[j]:.4f}]" for j in out
    )


def elbow_sides_differ(start: FloatArray, goal: FloatArray) -> bool:
    """Whether start and goal lie on opposite sides of the elbow singularity ``q4 = 0``."""
    return bool(start[3] * goal[3] < 0.0)


class StateValidity:
    """The validity test of the module docstring, callable on one configuration.

    Args:
        checker: The collision checker.
        clearance: Smallest clearance of a valid state [m].
        manipulability_floor: Smallest manipulability of a valid state.

    Attributes:
        calls: Number of configurations tested so far.
    """

    def __init__(
        self, checker: ClearanceChecker, *, clearance: float, manipulability_floor: float
    ) -> None:
        """Keep the checker and the thresholds; allocate the kernel scratch."""
        self.checker = checker
        self.clearance = clearance
        self.floor = manipulability_floor
        self.calls = 0
        self._scratch = new_scratch()

    def __call__(self, q: FloatArray) -> bool:
        """Whether q [rad] (7,) is valid."""
        self.calls += 1
        if (q < _Q_MIN).any() or (q > _Q_MAX).any():
            return False
        if self.floor > 0.0 and manipulability_one(q, self._scratch) < self.floor:
            return False
        return bool(self.checker.is_valid(q, self.clearance))

    def manipulability(self, q: npt.ArrayLike) -> FloatArray:
        """Manipulability of configurations (n, 7) -> (n,)."""
        qs = np.atleast_2d(np.asarray(q, dtype=np.float64))
        return np.array([manipulability_one(np.ascontiguousarray(x), self._scratch) for x in qs])

    def why_invalid(self, q: FloatArray) -> str:
        """``""`` for a valid q, otherwise what fails: the joints, the floor or the clearance."""
        violation = limit_violation(q)
        if violation:
            return f"outside the joint limits: {violation}"
        m = manipulability_one(q, self._scratch)
        if m < self.floor:
            return (
                f"manipulability {m:.2e} < floor {self.floor:.2e} (near a singularity, "
                f"q2 = {q[1]:.3f}, q4 = {q[3]:.3f}, q6 = {q[5]:.3f} rad)"
            )
        d = float(self.checker.clearance(q))
        if d >= self.clearance:
            return ""
        what = "in collision" if d < 0.0 else "too close"
        text = f"{what}: clearance {d * 1e3:.1f} mm < {self.clearance * 1e3:.1f} mm"
        if isinstance(self.checker, ProximityReporter):
            text += f" ({self.checker.closest(q)})"
        return text
