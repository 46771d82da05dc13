"""Rigid transforms as 4x4 homogeneous matrices, batched over leading dimensions."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray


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
