"""Single-pose versions of the batched geometry helpers, for the 1 kHz tick loop.

The batched helpers of :mod:`trocar.geometry.so3`, :mod:`trocar.geometry.se3` and
:mod:`trocar.rcm.metrics` validate and broadcast their arguments, which costs far more than the
arithmetic on one pose. These take exactly one well-formed float64 pose, vector or quaternion
(no validation: the callers own their arrays) and compute **bit-identical** results: the same
floating-point operations in the same order (the same numpy reductions and matrix products where
the order of a sum is numpy's business, Python float arithmetic where it is element by element or
a three-term sum, which numpy adds left to right).
A test checks each against its batched twin for equality on random inputs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from trocar.geometry.arrays import FloatArray


def norm_last(v: FloatArray) -> float:
    """``np.linalg.norm(v, axis=-1)`` of one 3-vector: ``sqrt`` of its sum of squares.

    numpy's reduction adds three terms left to right, ``(a0 + a1) + a2``, as done here.
    """
    return norm3(*v.tolist())


def norm3(x: float, y: float, z: float) -> float:
    """:func:`norm_last` of a 3-vector given as Python floats: ``sqrt((x x + y y) + z z)``."""
    return math.sqrt((x * x + y * y) + z * z)


def norm(v: FloatArray) -> float:
    """``np.linalg.norm(v)`` of one vector: ``sqrt(v . v)`` (on the vector made contiguous)."""
    flat = v.ravel(order="K")
    return math.sqrt(float(flat.dot(flat)))


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross(a, b)`` of two 3-vectors (each entry ``a_i b_j - a_j b_i``, as numpy does)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def pose(R: FloatArray, p: FloatArray) -> FloatArray:
    """``make_pose(R, p)`` of one rotation (3, 3) and translation (3,)."""
    X = np.zeros((4, 4))
    X[:3, :3] = R
    X[:3, 3] = p
    X[3, 3] = 1.0
    return X


def inverse(X: FloatArray) -> FloatArray:
    """``invert_pose(X)`` of one pose (4, 4): ``[[R^T, -R^T p], [0, 1]]``."""
    Rt = X[:3, :3].T
    return pose(Rt, -(Rt @ X[:3, 3:])[:, 0])


def rotation_distance(R_a: FloatArray, R_b: FloatArray) -> float:
    """``so3.rotation_distance(R_a, R_b)`` of two rotations (3, 3) [rad]."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (R_a.T @ R_b).tolist()
    w0, w1, w2 = m21 - m12, m02 - m20, m10 - m01
    cos = ((m00 + m11) + m22 - 1.0) / 2.0
    # atan2 stays numpy's (its float64 kernel can differ from the C library's in the last bit).
    return float(np.arctan2(math.sqrt((w0 * w0 + w1 * w1) + w2 * w2) / 2.0, cos))


def _rotation_rows(q: FloatArray) -> list[list[float]]:
    """The rows of the rotation of one quaternion ``(w, x, y, z)`` (4,), normalised."""
    w, x, y, z = (q / norm(q)).tolist()
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def rotation_of_quaternion(q: FloatArray) -> FloatArray:
    """``so3.matrix_from_quaternion(q)`` of one quaternion ``(w, x, y, z)`` (4,), normalised."""
    return np.array(_rotation_rows(q))


def pose_of_qpos(qpos: FloatArray) -> FloatArray:
    """The pose (4, 4) of one free joint's ``qpos`` (7,): position, then quaternion ``wxyz``.

    The same bits as ``make_pose(matrix_from_quaternion(qpos[3:]), qpos[:3])``.
    """
    rows = _rotation_rows(qpos[3:7])
    x, y, z = qpos[:3].tolist()
    return np.array([[*rows[0], x], [*rows[1], y], [*rows[2], z], [0.0, 0.0, 0.0, 1.0]])


def rcm_error(O_F: FloatArray, p: FloatArray, x_hat: FloatArray) -> float:
    """``rcm.metrics.rcm_error(O_F, p, x_hat)`` of one shaft: ``|(O_F - p) x x_hat / |x_hat||``."""
    return norm_last(cross(O_F - p, x_hat / norm_last(x_hat)))


def rcm_error_of_floats(O_F: Sequence[float], p: Sequence[float], x_hat: Sequence[float]) -> float:
    """:func:`rcm_error` on 3-vectors given as Python floats (the same operations and bits)."""
    a0, a1, a2 = x_hat
    length = norm3(a0, a1, a2)
    x0, x1, x2 = a0 / length, a1 / length, a2 / length
    d0, d1, d2 = O_F[0] - p[0], O_F[1] - p[1], O_F[2] - p[2]
    return norm3(d1 * x2 - d2 * x1, d2 * x0 - d0 * x2, d0 * x1 - d1 * x0)


def skew(v: FloatArray) -> FloatArray:
    """``so3.skew(v)`` of one vector (3,)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def axis_angle(axis: FloatArray, angle: float) -> FloatArray:
    """``so3.axis_angle(axis, angle)`` of one unit axis (3,) and angle [rad] (Rodrigues)."""
    k = skew(axis)
    a = np.float64(angle)
    return np.asarray(_EYE3 + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k))


__all__ = [
    "axis_angle",
    "cross",
    "inverse",
    "norm",
    "norm3",
    "norm_last",
    "pose",
    "pose_of_qpos",
    "rcm_error",
    "rcm_error_of_floats",
    "rotation_distance",
    "rotation_of_quaternion",
    "skew",
]
