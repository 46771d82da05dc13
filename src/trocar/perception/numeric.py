"""Small numeric helpers of the perception's hot paths, equal to numpy's own results.

:func:`numpy.median` and :func:`numpy.cross` spend most of their time on argument handling for
the short arrays of a frame (a line group's distances, a strip's runs, 3-vectors), and a frame
calls them dozens of times:

- :func:`median`: a partition at the middle (the two middles for an even count, averaged as
  :func:`numpy.median` does, ``(a + b) / 2``); the values must not hold NaN;
- :func:`cross3`: the cross product of two 3-vectors with numpy's formulas, term by term (the
  same IEEE operations, so the same bits);
- :func:`pixels_at`: ``image[ys, xs]`` of a contiguous image as one ``take`` of flat indices
  (numpy's two-array fancy indexing is several times slower for the few thousand pixels that
  the sub-pixel edges read).
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray

ScalarT = TypeVar("ScalarT", bound=np.generic)


def median(values: npt.NDArray[np.floating] | npt.NDArray[np.integer]) -> float:
    """The median of a non-empty 1-D array without NaN (``float(np.median(values))``)."""
    n = values.size
    if n == 0:
        raise ValueError("values must not be empty")
    k = n // 2
    if n % 2:
        return float(np.partition(values, k)[k])
    part = np.partition(values, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2.0)


def cross3(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """The cross product (3,) of two 3-vectors (``np.cross(a, b)`` for float vectors)."""
    a0, a1, a2 = (float(v) for v in np.asarray(a, dtype=float))
    b0, b1, b2 = (float(v) for v in np.asarray(b, dtype=float))
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def pixels_at(
    image: npt.NDArray[ScalarT], ys: npt.NDArray[np.int64], xs: npt.NDArray[np.int64]
) -> npt.NDArray[ScalarT]:
    """``image[ys, xs]`` (the index arrays' shape, then the channels) for indices inside it."""
    if not image.flags.c_contiguous:
        return np.asarray(image[ys, xs])
    h, w = image.shape[:2]
    flat = image.reshape(h * w, *image.shape[2:])
    return np.asarray(flat.take(ys * w + xs, axis=0))


__all__ = ["cross3", "median", "pixels_at"]
