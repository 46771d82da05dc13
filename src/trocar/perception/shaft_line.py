"""The line of a shaft among an image's blue pixels: RANSAC anchored at its handle, then widened.

:func:`fit_shaft` draws lines through one pixel near the handle and one anywhere and keeps the
line, passing near the handle's centre, that holds the most pixels within a tolerance;
:func:`widen` grows that core to the shaft's full width by refitting (see
:mod:`trocar.perception.detect`); :func:`strip_pixels` reads a mask along a line's strip only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.perception.numeric import pixels_at

#: RANSAC draws of the shaft line.
RANSAC_DRAWS = 128


def fit_shaft(
    pixels: FloatArray,
    near: npt.NDArray[np.int64],
    tolerance: float,
    seed: int,
    anchor: FloatArray,
    reach: float,
) -> npt.NDArray[np.bool_]:
    """RANSAC inliers of the line through one pixel of ``near`` and one of ``pixels``.

    Only lines that pass within ``reach`` [px] of ``anchor`` (the handle's centre: the shaft's
    axis runs through the handle) count, so a neighbour's shaft near the handle is not taken.
    """
    rng = np.random.default_rng(seed)
    P = pixels
    if len(near) == 0 or len(P) < 2:
        return np.zeros(len(P), dtype=bool)
    score = P[rng.choice(len(P), size=min(len(P), 600), replace=False)]
    a = near[rng.integers(len(near), size=RANSAC_DRAWS)].astype(float)
    b = P[rng.integers(len(P), size=RANSAC_DRAWS)]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    usable = length >= 3.0 * tolerance
    if not usable.any():
        return np.zeros(len(P), dtype=bool)
    a, d, length = a[usable], d[usable], length[usable]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    through = np.abs(np.einsum("ij,ij->i", anchor - a, normal)) <= reach
    if not through.any():
        return np.zeros(len(P), dtype=bool)
    a, normal = a[through], normal[through]
    k = _best_line(score, a, normal, tolerance)
    return np.asarray(np.abs(P @ normal[k] - a[k] @ normal[k]) <= tolerance)


@compiled
def _best_line(score: FloatArray, a: FloatArray, normal: FloatArray, tolerance: float) -> int:
    """The first line that has the most points of ``score`` (m, 2) within ``tolerance``.

    Line j passes through ``a[j]`` with unit normal ``normal[j]``.
    """
    best, best_count = 0, -1
    for j in range(len(a)):
        n0, n1 = normal[j, 0], normal[j, 1]
        c = a[j, 0] * n0 + a[j, 1] * n1
        count = 0
        for i in range(len(score)):
            if abs(score[i, 0] * n0 + score[i, 1] * n1 - c) <= tolerance:
                count += 1
        if count > best_count:
            best, best_count = j, count
    return best


def widen(
    pixels: FloatArray, inliers: npt.NDArray[np.bool_], shaft_width: float
) -> npt.NDArray[np.bool_]:
    """Grow RANSAC's core of the shaft to its full width.

    Refit the line (total least squares, :func:`trocar.perception.stereo.fit_line`), keep the
    pixels within half a width and 2 px of it (a neighbour's shaft that runs close is left out),
    twice.
    """
    return np.asarray(_widen(pixels, inliers, shaft_width / 2 + 2.0))


@compiled
def _widen(
    pixels: FloatArray, inliers: npt.NDArray[np.bool_], reach: float
) -> npt.NDArray[np.bool_]:
    """:func:`widen` with the band's half-width ``reach`` [px], in one pass per refit."""
    keep = inliers.copy()
    for _ in range(2):
        n, sx, sy = 0, 0.0, 0.0
        for i in range(len(pixels)):
            if keep[i]:
                n, sx, sy = n + 1, sx + pixels[i, 0], sy + pixels[i, 1]
        if n < 2:
            return keep
        mx, my = sx / n, sy / n
        sxx = sxy = syy = 0.0
        for i in range(len(pixels)):
            if keep[i]:
                dx, dy = pixels[i, 0] - mx, pixels[i, 1] - my
                sxx, sxy, syy = sxx + dx * dx, sxy + dx * dy, syy + dy * dy
        angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
        n0, n1 = -np.sin(angle), np.cos(angle)
        c = mx * n0 + my * n1
        for i in range(len(pixels)):
            keep[i] = abs(pixels[i, 0] * n0 + pixels[i, 1] * n1 - c) <= reach
    return keep


def strip_pixels(
    mask: npt.NDArray[np.bool_],
    box: tuple[slice, slice],
    point: FloatArray,
    direction: FloatArray,
    half_width: float,
) -> npt.NDArray[np.int64]:
    """The (x, y) (n, 2) of a mask's pixels in ``box`` within ``half_width`` of a line.

    Only the pixels of the line's strip are looked at: along the line's major image axis, each
    row (or column) of the box holds the few pixels within ``half_width`` of the line.
    """
    rows, cols = box
    steep = abs(direction[1]) >= abs(direction[0])
    # (u, v): v along the major axis (rows of a steep line), u across it.
    d_u, d_v = (direction[0], direction[1]) if steep else (direction[1], direction[0])
    p_u, p_v = (point[0], point[1]) if steep else (point[1], point[0])
    major, minor = (rows, cols) if steep else (cols, rows)
    v = np.arange(major.start, major.stop)
    centre_u = p_u + (v - p_v) * (d_u / d_v)
    reach = half_width / abs(d_v)
    u = np.floor(centre_u - reach).astype(np.int64)[:, None] + np.arange(int(2 * reach) + 3)
    v = np.broadcast_to(v[:, None], u.shape)
    inside = (u >= minor.start) & (u < minor.stop)
    u, v = u[inside], v[inside]
    x, y = (u, v) if steep else (v, u)
    off = (x - point[0]) * -direction[1] + (y - point[1]) * direction[0]
    keep = (np.abs(off) <= half_width) & pixels_at(mask, y, x)
    return np.column_stack([x[keep], y[keep]]).astype(np.int64)


__all__ = ["RANSAC_DRAWS", "fit_shaft", "strip_pixels", "widen"]
