"""Rotations in 3-D: elementary rotations, skew matrices, axis-angle, rotation distance.

All functions are batched over leading dimensions and use float64 arrays.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray


def rot_x(angle: npt.ArrayLike) -> FloatArray:
    """Rotation matrices about x by ``angle`` [rad], shape (..., 3, 3)."""
    return _elementary(np.asarray(angle, dtype=np.float64), 0)


def rot_y(angle: npt.ArrayLike) -> FloatArray:
    """Rotation matrices about y by ``angle`` [rad], shape (..., 3, 3)."""
    return _elementary(np.asarray(angle, dtype=np.float64), 1)


def rot_z(angle: npt.ArrayLike) -> FloatArray:
    """Rotation matrices about z by ``angle`` [rad], shape (..., 3, 3)."""
    return _elementary(np.asarray(angle, dtype=np.float64), 2)


def _elementary(angle: FloatArray, axis: int) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*angle.shape, 3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def skew(v: npt.ArrayLike) -> FloatArray:
    """Skew-symmetric matrices ``[v]x`` with ``[v]x w = v x w``, shape (..., 3, 3)."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def axis_angle(axis: npt.ArrayLike, angle: npt.ArrayLike) -> FloatArray:
    """Rotation matrices about unit ``axis`` by ``angle`` [rad] (Rodrigues' formula).

    ``R = I + sin(angle) [u]x + (1 - cos(angle)) [u]x^2``.
    """
    k = skew(axis)
    a = np.asarray(angle, dtype=np.float64)[..., None, None]
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


def rotation_distance(R_a: npt.ArrayLike, R_b: npt.ArrayLike) -> FloatArray:
    """Angle [rad] of the relative rotation ``R_a^T R_b``, accurate near zero.

    Uses ``atan2(|vee(M - M^T)| / 2, (tr M - 1) / 2)``, which keeps full precision for tiny
    angles where ``arccos`` of the trace would not.
    """
    M = np.swapaxes(np.asarray(R_a, dtype=np.float64), -1, -2) @ np.asarray(R_b, dtype=np.float64)
    w = np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )
    cos = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.asarray(np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, cos))


def wrap_angle(angle: npt.ArrayLike) -> FloatArray:
    """Wrap angles [rad] into [-pi, pi)."""
    a = np.asarray(angle, dtype=np.float64)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def rotation_vector(R: npt.ArrayLike) -> FloatArray:
    """Rotation vector ``log(R)^vee`` [rad] of one rotation matrix, accurate at 0 and near pi.

    With ``w = vee(R - R^T) = 2 sin(theta) u`` and ``theta = atan2(|w| / 2, (tr R - 1) / 2)``:
    ``theta u = w theta / (2 sin theta)`` for theta <= pi/2; beyond, u comes from the symmetric
    part ``(R + R^T) / 2 = cos(theta) I + (1 - cos(theta)) u u^T`` (its sign from w).
    """
    M = np.asarray(R, dtype=np.float64)
    w = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = 0.5 * float(np.sqrt(w @ w))
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    theta = float(np.arctan2(s, c))
    if c >= 0.0:
        return np.asarray(w * (0.5 if s == 0.0 else 0.5 * theta / s))
    B = 0.5 * (M + M.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    u = B[:, k] / np.sqrt(B[k, k] * (1.0 - c))
    return np.asarray((theta if u @ w >= 0.0 else -theta) * u)


def quaternion_from_matrix(R: npt.ArrayLike) -> FloatArray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` of one rotation matrix (Shepperd)."""
    M = np.asarray(R, dtype=np.float64)
    trace = M[0, 0] + M[1, 1] + M[2, 2]
    k = int(np.argmax([trace, M[0, 0], M[1, 1], M[2, 2]]))
    if k == 0:
        r = np.sqrt(1.0 + trace)
        q = [r, (M[2, 1] - M[1, 2]) / r, (M[0, 2] - M[2, 0]) / r, (M[1, 0] - M[0, 1]) / r]
    elif k == 1:
        r = np.sqrt(1.0 + M[0, 0] - M[1, 1] - M[2, 2])
        q = [(M[2, 1] - M[1, 2]) / r, r, (M[0, 1] + M[1, 0]) / r, (M[0, 2] + M[2, 0]) / r]
    elif k == 2:
        r = np.sqrt(1.0 - M[0, 0] + M[1, 1] - M[2, 2])
        q = [(M[0, 2] - M[2, 0]) / r, (M[0, 1] + M[1, 0]) / r, r, (M[1, 2] + M[2, 1]) / r]
    else:
        r = np.sqrt(1.0 - M[0, 0] - M[1, 1] + M[2, 2])
        q = [(M[1, 0] - M[0, 1]) / r, (M[0, 2] + M[2, 0]) / r, (M[1, 2] + M[2, 1]) / r, r]
    out = 0.5 * np.array(q)
    return out if out[0] >= 0.0 else -out


def matrix_from_quaternion(q: npt.ArrayLike) -> FloatArray:
    """Rotation matrix of the quaternion ``(w, x, y, z)``, normalised first."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
