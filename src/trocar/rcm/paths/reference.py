"""The tip paths of the paper's experiments (the paper), in the fulcrum frame {F}."""

from __future__ import annotations

from typing import Literal

from trocar.rcm.paths.circular import Circle, Helix
from trocar.rcm.paths.errors import PathParameterError
from trocar.rcm.paths.line import Line


def rp3b_line() -> Line:
    """The headline "RP3b" tip line: (0, 0, -0.1) to (0, 0.1, -0.1) [m], 0.1 m deep.

    Its :meth:`~trocar.rcm.paths.TipPath.reversed` is the "pivot_reverse" line.
    """
    return Line((0.0, 0.0, -0.1), (0.0, 0.1, -0.1))


def reference_circle() -> Circle:
    """Circle of radius 0.1 m about (0, 0, -0.1) [m] in the plane z = -0.1, from +x, about +z."""
    return Circle((0.0, 0.0, -0.1), 0.1)


def reference_helix(*, direction: Literal["deeper", "shallower"]) -> Helix:
    """Helix r0 = 0.1 m, 3 turns, beta = 0.05 m per turn, starting on the axis point (0, 0, -0.3).

    The paper gives ``z = z0 +- beta s`` without fixing the sign, so the caller chooses:
    ``"deeper"`` (pitch -0.05, ends at z = -0.45 m) or ``"shallower"`` (pitch +0.05, ends at
    z = -0.15 m).

    Raises:
        PathParameterError: ``direction`` is neither ``"deeper"`` nor ``"shallower"``.
    """
    pitches = {"deeper": -0.05, "shallower": 0.05}
    if direction not in pitches:
        raise PathParameterError(f"direction must be 'deeper' or 'shallower', got {direction!r}")
    return Helix((0.0, 0.0, -0.3), 0.1, pitch=pitches[direction], turns=3.0)
