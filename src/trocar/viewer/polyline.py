"""Paths drawn as line segments, simplified to what a drawing can show: :func:`polyline`.

A run logs its tip every millisecond: a 60 s run gives about 50 000 points on a path a browser
draws as a few hundred visible segments. The viewer's lines are drawn one instance per segment,
and software WebGL (no GPU) pays a fixed cost per instance whatever its size on screen, so the
points are first simplified by the Ramer-Douglas-Peucker rule (:func:`simplified`): every logged
point stays within :data:`PATH_TOLERANCE` of the drawn segments. Drawing an evenly subsampled
2000 of the rp3b run's 48 089 planned points, as the viewer did before, strayed up to 92 um from
them in 1999 segments; the simplified path keeps to 50 um in about 530.

Even 530 line instances cost the browser's GPU process about 17 ms a frame in software WebGL
(rp3b at 1280x577, see the README), so the viewer draws a path as one triangle mesh instead
(:func:`tube`): a thin prism around each segment, one draw call whatever the number of
segments.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray

#: How far a logged point may lie from the drawn path [m].
PATH_TOLERANCE = 5e-5
#: Points per drawn path at most (beyond it, the simplified points are subsampled evenly).
PATH_POINTS = 2000
#: Radius of a drawn path's tube [m] (a pixel wide or more in the overview) and its sides.
TUBE_RADIUS, TUBE_SIDES = 2e-3, 4


def _distances(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distances (n,) of ``points`` (n, 3) from the segment ``a``-``b`` [m]."""
    seg = b - a
    d = points - a
    length2 = float(seg @ seg)
    t = np.clip(d @ seg / length2, 0.0, 1.0) if length2 > 0.0 else np.zeros(len(d))
    return np.asarray(np.linalg.norm(d - t[:, None] * seg, axis=1), dtype=np.float64)


def simplified(points: npt.ArrayLike, tolerance: float) -> npt.NDArray[np.intp]:
    """Indices of the points (n, 3) that Ramer-Douglas-Peucker keeps at ``tolerance`` [m].

    The first and the last point are kept; every other point lies within ``tolerance`` of the
    segment between the kept points around it.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) <= 2:
        return np.arange(len(p))
    keep = np.zeros(len(p), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        distance = _distances(p[a + 1 : b], p[a], p[b])
        i = int(np.argmax(distance))
        if distance[i] > tolerance:
            k = a + 1 + i
            keep[k] = True
            stack += [(a, k), (k, b)]
    return np.flatnonzero(keep)


def polyline(
    points: npt.ArrayLike, tolerance: float = PATH_TOLERANCE, limit: int = PATH_POINTS
) -> FloatArray:
    """Segments (m, 2, 3) joining the finite points (n, 3) in order, simplified.

    Args:
        points: The path's points [m]; rows with a NaN are left out.
        tolerance: How far a point may lie from the segments [m] (0: every point kept).
        limit: Points at most (the simplified ones are subsampled evenly beyond it).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if tolerance > 0.0:
        p = p[simplified(p, tolerance)]
    if len(p) > limit:
        p = p[np.linspace(0, len(p) - 1, limit).astype(int)]
    if len(p) < 2:
        return np.zeros((0, 2, 3))
    return np.stack([p[:-1], p[1:]], axis=1)


def tube(
    segments: npt.ArrayLike, radius: float = TUBE_RADIUS, sides: int = TUBE_SIDES
) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """A closed-sided prism of ``sides`` faces and ``radius`` [m] around each segment (m, 2, 3).

    Returns:
        Vertices (2 * sides * m, 3) [m]: each segment's ring at its start, then at its end, every
        vertex at ``radius`` from the segment's line; and triangles (2 * sides * m, 3), wound
        counter-clockwise seen from outside. Zero-length segments are left out.
    """
    if sides < 3 or not radius > 0.0:
        raise ValueError(f"tube: sides must be >= 3 and radius > 0, got {sides} and {radius}")
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    d = seg[:, 1] - seg[:, 0]
    length = np.linalg.norm(d, axis=1)
    seg, d = seg[length > 0.0], d[length > 0.0] / length[length > 0.0, None]
    # A unit normal of each direction: across z, or across x for a segment along z.
    u = np.cross(d, [0.0, 0.0, 1.0])
    along_z = np.linalg.norm(u, axis=1) < 1e-6
    u[along_z] = np.cross(d[along_z], [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(d, u)
    a = 2.0 * np.pi * np.arange(sides) / sides
    ring = radius * (np.cos(a)[None, :, None] * u[:, None] + np.sin(a)[None, :, None] * w[:, None])
    vertices = np.concatenate([seg[:, :1] + ring, seg[:, 1:] + ring], axis=1)  # (m, 2 sides, 3)
    j = np.arange(sides)
    k = (j + 1) % sides
    one = np.concatenate([np.stack([j, k, sides + k], 1), np.stack([j, sides + k, sides + j], 1)])
    faces = one[None] + (2 * sides * np.arange(len(seg)))[:, None, None]
    return vertices.reshape(-1, 3), faces.reshape(-1, 3).astype(np.int32)


__all__ = ["PATH_POINTS", "PATH_TOLERANCE", "TUBE_RADIUS", "polyline", "simplified", "tube"]
