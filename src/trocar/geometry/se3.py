"""Rigid transforms as 4x4 homogeneous matrices, batched over leading dimensions."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import axis_angle


def make_pose(R: npt.ArrayLike, p: npt.ArrayLike) -> FloatArray:
    """Assemble poses ``[[R, p], [0, 1]]`` from rotations (..., 3, 3) and translations (..., 3)."""
    R = np.asarray(R, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    X = np.zeros((*shape, 4, 4))
    X[..., :3, :3] = R
    X[..., :3, 3] = p
    X[..., 3, 3] = 1.0
    return X


def invert_pose(X: npt.ArrayLike) -> FloatArray:
    """Inverse of rigid transforms: ``[[R^T, -R^T p], [0, 1]]``."""
    X = np.asarray(X, dtype=np.float64)
    Rt = np.swapaxes(X[..., :3, :3], -1, -2)
    return make_pose(Rt, -(Rt @ X[..., :3, 3:])[..., 0])


def translation(p: npt.ArrayLike) -> FloatArray:
    """Pure translations by ``p`` (..., 3) [m]."""
    p = np.asarray(p, dtype=np.float64)
    return make_pose(np.broadcast_to(np.eye(3), (*p.shape[:-1], 3, 3)), p)


def perturb_pose(
    X: FloatArray, rng: np.random.Generator, position_std: float, rotation_std: float
) -> FloatArray:
    """Add Gaussian noise to one pose ``X`` (4, 4) in place and return it.

    First a position offset of ``position_std`` [m] per axis, then a left-multiplied rotation
    ``exp([w]x)`` with ``w ~ N(0, rotation_std^2 I)`` [rad]. A zero deviation draws nothing from
    ``rng``.
    """
    if position_std > 0.0:
        X[:3, 3] += rng.normal(0.0, position_std, 3)
    if rotation_std > 0.0:
        w = rng.normal(0.0, rotation_std, 3)
        angle = float(np.linalg.norm(w))
        if angle > 0.0:
            X[:3, :3] = axis_angle(w / angle, angle) @ X[:3, :3]
    return X
