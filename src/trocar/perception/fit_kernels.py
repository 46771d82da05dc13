"""Compiled residuals of the pose fits: projected lines and band centroids for a batch of poses.

The Gauss-Newton fits of :mod:`trocar.perception.pose_fit` and :mod:`trocar.perception.band_fit`
evaluate their residuals at a pose and at its finite-difference probes, a few times per
instrument; as numpy expressions over arrays of a few points each, that is mostly the cost of
dispatching dozens of small operations. These kernels compute the same quantities point by
point (the same formulas; sums in another order, so the results agree to rounding, not bit for
bit; the tests compare them with the numpy expressions).

Projection: a world point P maps to the homogeneous pixel ``M P + m`` with ``M = K R_WC^T`` and
``m = -M p_WC``.
"""

from __future__ import annotations

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.perception.camera import Calibration


def camera_map(camera: Calibration) -> tuple[FloatArray, FloatArray]:
    """``(M, m)`` of a camera (module docstring): contiguous (3, 3) and (3,)."""
    M = np.ascontiguousarray(np.asarray(camera.K, dtype=float) @ camera.X_WC[:3, :3].T)
    return M, np.asarray(-M @ camera.X_WC[:3, 3])


@compiled
def _quad_centroid(u: FloatArray, v: FloatArray) -> tuple[float, float]:
    """Area centroid of the quadrilateral with corners (u[k], v[k]), k = 0..3 (shoelace)."""
    area = cx = cy = 0.0
    for k in range(4):
        j = (k + 1) % 4
        cross = u[k] * v[j] - u[j] * v[k]
        area += cross
        cx += (u[k] + u[j]) * cross
        cy += (v[k] + v[j]) * cross
    area /= 2.0
    return cx / (6.0 * area), cy / (6.0 * area)


@compiled
def view_distances(
    M: FloatArray,
    m: FloatArray,
    points_I: FloatArray,
    seen: FloatArray,
    band: FloatArray,
    R: FloatArray,
    p: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """One image's line distances (B, n, 2) [px] and band-centroid offsets (B, 2) [px].

    Args:
        M: ``K R_WC^T`` (3, 3).
        m: ``-M p_WC`` (3,).
        points_I: The n lines' two points each, then the band's four outer corners, in I
            (2 n + 4, 3) [m].
        seen: Each line's two observed image points (n, 2, 2) [px].
        band: The band blob's centre of mass (2,) [px].
        R: Rotations (B, 3, 3) of the poses.
        p: Origins (B, 3) of the poses [m].

    Returns:
        The signed distances of each line's observed points from the line through its two
        projected points, and the projected band face's area centroid less ``band``.
    """
    batch, n = R.shape[0], seen.shape[0]
    count = points_I.shape[0]
    far = np.empty((batch, n, 2))
    offset = np.empty((batch, 2))
    u = np.empty(count)
    v = np.empty(count)
    A = np.empty((3, 3))
    b = np.empty(3)
    for k in range(batch):
        for i in range(3):
            b[i] = m[i] + M[i, 0] * p[k, 0] + M[i, 1] * p[k, 1] + M[i, 2] * p[k, 2]
            for j in range(3):
                A[i, j] = M[i, 0] * R[k, 0, j] + M[i, 1] * R[k, 1, j] + M[i, 2] * R[k, 2, j]
        for q in range(count):
            x, y, z = points_I[q, 0], points_I[q, 1], points_I[q, 2]
            h0 = A[0, 0] * x + A[0, 1] * y + A[0, 2] * z + b[0]
            h1 = A[1, 0] * x + A[1, 1] * y + A[1, 2] * z + b[1]
            h2 = A[2, 0] * x + A[2, 1] * y + A[2, 2] * z + b[2]
            u[q], v[q] = h0 / h2, h1 / h2
        for g in range(n):
            du, dv = u[2 * g + 1] - u[2 * g], v[2 * g + 1] - v[2 * g]
            length = np.sqrt(du * du + dv * dv)
            nu, nv = -dv / length, du / length
            for s in range(2):
                far[k, g, s] = (seen[g, s, 0] - u[2 * g]) * nu + (seen[g, s, 1] - v[2 * g]) * nv
        cx, cy = _quad_centroid(u[2 * n :], v[2 * n :])
        offset[k, 0], offset[k, 1] = cx - band[0], cy - band[1]
    return far, offset


@compiled
def band_centroids(corners: FloatArray, M: FloatArray, m: FloatArray) -> FloatArray:
    """Area centroids (B, 2) [px] of the images of quadrilaterals with world corners (B, 4, 3).

    ``M``, ``m``: the camera's projection (module docstring).
    """
    out = np.empty((corners.shape[0], 2))
    u = np.empty(4)
    v = np.empty(4)
    for k in range(corners.shape[0]):
        for q in range(4):
            x, y, z = corners[k, q, 0], corners[k, q, 1], corners[k, q, 2]
            h0 = M[0, 0] * x + M[0, 1] * y + M[0, 2] * z + m[0]
            h1 = M[1, 0] * x + M[1, 1] * y + M[1, 2] * z + m[1]
            h2 = M[2, 0] * x + M[2, 1] * y + M[2, 2] * z + m[2]
            u[q], v[q] = h0 / h2, h1 / h2
        out[k, 0], out[k, 1] = _quad_centroid(u, v)
    return out


__all__ = ["band_centroids", "camera_map", "view_distances"]
