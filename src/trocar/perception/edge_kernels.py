"""Compiled per-row reading of anti-aliased edges: the inner loops of the sub-pixel edges.

:mod:`trocar.perception.subpixel` (a shaft's two edges, row by row) and
:mod:`trocar.perception.handle_edges` (a handle's step edges in windows) read a few pixels per
row and turn their colours into coverages. As numpy expressions over a frame's few thousand rows
that is dozens of small array operations per call; these kernels do the same arithmetic row by
row in one pass, in the same IEEE operations and order (float32 colours, sums over the channels
left to right, float64 positions), so that their results are the numpy expressions' bit for bit
(the tests compare them).

A pixel is addressed by ``(along, across)``: the row and column for a steep line (``steep``
true), the column and row otherwise.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]
Image = npt.NDArray[np.uint8]


@compiled
def _channel(image: Image, steep: bool, along: int, across: int, c: int) -> np.float32:
    """One channel of the pixel at (along, across), as float32."""
    if steep:
        return np.float32(image[along, across, c])
    return np.float32(image[across, along, c])


@compiled
def _flat_pair(image: Image, steep: bool, along: int, a: int, b: int, levels: int) -> bool:
    """Whether the pixels ``a`` and ``b`` of a row agree within ``levels`` in every channel."""
    for c in range(3):
        if steep:
            d = np.int64(image[along, a, c]) - np.int64(image[along, b, c])
        else:
            d = np.int64(image[a, along, c]) - np.int64(image[b, along, c])
        if abs(d) > levels:
            return False
    return True


@compiled
def _coverage(
    image: Image, steep: bool, along: int, out: int, pixel: int, inside: int, min_norm: float
) -> np.float32:
    """Coverage of ``pixel`` on the colour segment from pixel ``out`` to pixel ``inside``.

    ``clip((p - c_out) . (c_in - c_out) / |c_in - c_out|^2, 0, 1)`` in float32; NaN when
    ``|c_in - c_out|^2 < min_norm``.
    """
    norm = np.float32(0.0)
    dot = np.float32(0.0)
    for c in range(3):
        c_out = _channel(image, steep, along, out, c)
        span = _channel(image, steep, along, inside, c) - c_out
        p = _channel(image, steep, along, pixel, c) - c_out
        if c == 0:
            norm, dot = span * span, p * span
        else:
            norm, dot = norm + span * span, dot + p * span
    if norm < np.float32(min_norm):
        return np.float32(np.nan)
    return np.float32(min(max(dot / norm, np.float32(0.0)), np.float32(1.0)))


@compiled
def strip_rows(
    image: Image,
    steep: bool,
    rows: IntArray,
    lo: IntArray,
    hi: IntArray,
    flat_levels: int,
    min_norm: float,
) -> tuple[FloatArray, BoolArray]:
    """The centre (n,) [px, across] of a strip between its edges in each row, and flatness.

    Row i's strip runs from pixel ``lo[i]`` to ``hi[i]`` (across); each edge reads the four
    pixels from two outside to one inside it (:mod:`trocar.perception.subpixel`). ``flat[i]``:
    the background pixels two and three outside each edge agree within ``flat_levels``.
    """
    n = len(rows)
    mid = np.empty(n)
    flat = np.empty(n, dtype=np.bool_)
    for i in range(n):
        r, a, b = rows[i], lo[i], hi[i]
        flat[i] = _flat_pair(image, steep, r, a - 3, a - 2, flat_levels) and _flat_pair(
            image, steep, r, b + 3, b + 2, flat_levels
        )
        a_out = _coverage(image, steep, r, a - 2, a - 1, a + 1, min_norm)
        a_edge = _coverage(image, steep, r, a - 2, a, a + 1, min_norm)
        b_out = _coverage(image, steep, r, b + 2, b + 1, b - 1, min_norm)
        b_edge = _coverage(image, steep, r, b + 2, b, b - 1, min_norm)
        left = float(a) + 0.5 - float(a_edge) - float(a_out)
        right = float(b) - 0.5 + float(b_edge) + float(b_out)
        mid[i] = (left + right) / 2.0
    return mid, flat


@compiled
def step_windows(
    image: Image,
    steep: bool,
    rows: IntArray,
    start: IntArray,
    half_window: int,
    flat_levels: int,
    min_norm: float,
) -> tuple[FloatArray, BoolArray]:
    """The step edge's position (n,) [px, across] in each row's window, and flatness.

    Row i's window runs over the ``2 half_window + 1`` pixels from ``start[i]``; the two outer
    pixels of each side give its colour (their mean); the edge lies ``sum(1 - alpha)`` pixels
    from the window's start (:mod:`trocar.perception.handle_edges`). ``flat[i]``: each side's two
    outer pixels agree within ``flat_levels``.
    """
    n = len(rows)
    size = 2 * half_window + 1
    edge = np.empty(n)
    flat = np.empty(n, dtype=np.bool_)
    c_a = np.empty(3, dtype=np.float32)
    span = np.empty(3, dtype=np.float32)
    for i in range(n):
        r, s = rows[i], start[i]
        flat[i] = _flat_pair(image, steep, r, s, s + 1, flat_levels) and _flat_pair(
            image, steep, r, s + size - 1, s + size - 2, flat_levels
        )
        norm = np.float32(0.0)
        for c in range(3):
            a = (_channel(image, steep, r, s, c) + _channel(image, steep, r, s + 1, c)) / 2.0
            b = (
                _channel(image, steep, r, s + size - 1, c)
                + _channel(image, steep, r, s + size - 2, c)
            ) / 2.0
            c_a[c], span[c] = a, b - a
            norm = span[0] * span[0] if c == 0 else norm + span[c] * span[c]
        if norm < np.float32(min_norm):
            edge[i] = np.nan
            continue
        ones = np.float32(0.0)
        for j in range(size):
            dot = np.float32(0.0)
            for c in range(3):
                term = (_channel(image, steep, r, s + j, c) - c_a[c]) * span[c]
                dot = term if c == 0 else dot + term
            alpha = min(max(dot / norm, np.float32(0.0)), np.float32(1.0))
            ones = np.float32(1.0) - alpha if j == 0 else ones + (np.float32(1.0) - alpha)
        edge[i] = float(s) - 0.5 + float(ones)
    return edge, flat


__all__ = ["step_windows", "strip_rows"]
