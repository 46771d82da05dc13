"""Triangle meshes of the primitive shapes of a model (box, cylinder, capsule, sphere, plane).

Each function returns ``(vertices, faces)``: vertices (n, 3) [m] in the shape's own frame
(MuJoCo's conventions: a cylinder or capsule along its z axis, sizes as half-lengths and radii)
and faces (m, 3) int32 vertex indices, counter-clockwise seen from outside. A viewer draws them;
nothing here is used for collision.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray

#: Triangle indices (m, 3).
Faces = npt.NDArray[np.int32]
#: Segments around a cylinder, capsule or sphere (enough for a smooth look at viewer scale).
SEGMENTS = 16


def box(half: npt.ArrayLike) -> tuple[FloatArray, Faces]:
    """A box of half-extents ``half`` (3,) [m] centred on the origin (8 vertices, 12 triangles)."""
    h = np.asarray(half, dtype=np.float64).reshape(3)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ],
        dtype=np.int32,
    )  # fmt: skip
    return corners * h, faces


def _rings(profile: FloatArray, segments: int) -> tuple[FloatArray, Faces]:
    """A surface of revolution about z of ``profile`` (k, 2) rows (radius, z), bottom to top."""
    k = profile.shape[0]
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    vertices = np.concatenate(
        [np.column_stack([r * ring, np.full(segments, z)]) for r, z in profile]
    )
    faces: list[list[int]] = []
    for i in range(k - 1):
        for j in range(segments):
            a0, a1 = i * segments + j, i * segments + (j + 1) % segments
            b0, b1 = a0 + segments, a1 + segments
            faces += [[a0, a1, b1], [a0, b1, b0]]
    bottom, top = len(vertices), len(vertices) + 1
    vertices = np.vstack([vertices, [0.0, 0.0, profile[0, 1]], [0.0, 0.0, profile[-1, 1]]])
    last = (k - 1) * segments
    for j in range(segments):
        faces.append([bottom, (j + 1) % segments, j])
        faces.append([top, last + j, last + (j + 1) % segments])
    return vertices, np.asarray(faces, dtype=np.int32)


def cylinder(
    radius: float, half_length: float, segments: int = SEGMENTS
) -> tuple[FloatArray, Faces]:
    """A closed cylinder of ``radius`` [m] from ``z = -half_length`` to ``+half_length`` [m]."""
    return _rings(np.array([[radius, -half_length], [radius, half_length]]), segments)


def capsule(
    radius: float, half_length: float, segments: int = SEGMENTS
) -> tuple[FloatArray, Faces]:
    """A capsule: a cylinder of ``radius`` and ``half_length`` [m] with hemispherical caps."""
    b = np.linspace(-np.pi / 2, 0.0, segments // 4 + 1)
    lower = np.column_stack([radius * np.cos(b), -half_length + radius * np.sin(b)])
    upper = np.column_stack([radius * np.cos(-b[::-1]), half_length - radius * np.sin(-b[::-1])])
    profile = np.vstack([lower[1:], upper[:-1]])
    return _rings(profile, segments)


def sphere(radius: float, segments: int = SEGMENTS) -> tuple[FloatArray, Faces]:
    """A sphere of ``radius`` [m] (a surface of revolution with ``segments // 2`` bands)."""
    b = np.linspace(-np.pi / 2, np.pi / 2, segments // 2 + 1)[1:-1]
    return _rings(np.column_stack([radius * np.cos(b), radius * np.sin(b)]), segments)


def plane(half_x: float, half_y: float) -> tuple[FloatArray, Faces]:
    """A rectangle of half-extents (``half_x``, ``half_y``) [m] in z = 0, facing +z."""
    v = np.array(
        [[-half_x, -half_y, 0], [half_x, -half_y, 0], [half_x, half_y, 0], [-half_x, half_y, 0]]
    )
    return v.astype(np.float64), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)


def transformed(vertices: FloatArray, X: FloatArray) -> FloatArray:
    """Vertices (n, 3) moved by the pose ``X`` (4, 4)."""
    return np.asarray(vertices @ X[:3, :3].T + X[:3, 3], dtype=np.float64)


__all__ = ["SEGMENTS", "Faces", "box", "capsule", "cylinder", "plane", "sphere", "transformed"]
