"""The world's per-tick actuation arithmetic, compiled: commands checked, clipped and written.

:meth:`trocar.sim.world.World.step` writes the arm torques and the hand targets into MuJoCo's
``ctrl`` every tick; done with numpy that is a handful of calls on 7 and 4 values each (a finiteness
check, two clips, a comparison). :func:`clip_into` does it in one compiled call, with the values of
``numpy.minimum(numpy.maximum(x, low), high)`` (a test checks the bits).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled


@compiled
def _clip_into(
    values: FloatArray,
    low: FloatArray,
    high: FloatArray,
    out: FloatArray,
    index: npt.NDArray[np.intp],
) -> tuple[bool, bool]:
    n = values.shape[0]
    for i in range(n):
        x = values[i]
        if not np.isfinite(x):
            return False, False
    clipped = False
    for i in range(n):
        x = values[i]
        y = x
        if y < low[i]:
            y = low[i]
        if y > high[i]:
            y = high[i]
        clipped = clipped or y != x
        out[index[i]] = y
    return True, clipped


def clip_into(
    values: FloatArray,
    low: FloatArray,
    high: FloatArray,
    out: FloatArray,
    index: npt.NDArray[np.intp],
) -> tuple[bool, bool]:
    """Write ``clip(values, low, high)`` into ``out[index]``; (all finite, any clipped).

    Args:
        values: The commands (n,), float64.
        low: Lower limits (n,).
        high: Upper limits (n,).
        out: The array written (MuJoCo's ``ctrl``).
        index: Where in ``out`` each value goes (n,).

    Returns:
        Whether every value was finite (nothing is written otherwise) and whether any was clipped.
    """
    finite, clipped = _clip_into(values, low, high, out, index)
    return bool(finite), bool(clipped)


__all__ = ["clip_into"]
