"""Compiled pieces of the world's sense: one call per tick where numpy would make a dozen.

Each kernel does the same IEEE operations, in the same order, as the code it stands for (tests
check the bits): :func:`rim_contact` the test of ``World._rim_force`` whether any contact joins the
instrument and the phantom, :func:`pose_of_unit_quaternion` the arithmetic of
:func:`trocar.geometry.single.pose_of_qpos` once the quaternion's norm is known (that norm stays
numpy's dot product, whose order of summation is the BLAS library's).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry import single
from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled


@compiled
def rim_contact(geom: npt.NDArray[np.int32], code: npt.NDArray[np.int64]) -> bool:
    """Whether a contact's geoms (n, 2) have codes multiplying to 2 (see ``World._rim_code``)."""
    for i in range(geom.shape[0]):  # noqa: SIM110 (a loop numba compiles)
        if code[geom[i, 0]] * code[geom[i, 1]] == 2:
            return True
    return False


@compiled
def pose_of_unit_quaternion(qpos: FloatArray, length: float) -> FloatArray:
    """The pose (4, 4) of a free joint's ``qpos`` (7,) whose quaternion has the norm ``length``.

    The operations of :func:`trocar.geometry.single.pose_of_qpos`: the quaternion divided by its
    norm, then the rotation's entries as Python computes them (``1 - 2 (y y + z z)``, ...).
    """
    w = qpos[3] / length
    x = qpos[4] / length
    y = qpos[5] / length
    z = qpos[6] / length
    X = np.empty((4, 4))
    X[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    X[0, 1] = 2.0 * (x * y - w * z)
    X[0, 2] = 2.0 * (x * z + w * y)
    X[1, 0] = 2.0 * (x * y + w * z)
    X[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    X[1, 2] = 2.0 * (y * z - w * x)
    X[2, 0] = 2.0 * (x * z - w * y)
    X[2, 1] = 2.0 * (y * z + w * x)
    X[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    X[0, 3] = qpos[0]
    X[1, 3] = qpos[1]
    X[2, 3] = qpos[2]
    X[3, 0] = 0.0
    X[3, 1] = 0.0
    X[3, 2] = 0.0
    X[3, 3] = 1.0
    return X


def pose_of_qpos(qpos: FloatArray) -> FloatArray:
    """:func:`trocar.geometry.single.pose_of_qpos` of one free joint's ``qpos`` (7,), same bits."""
    return pose_of_unit_quaternion(qpos, single.norm(qpos[3:7]))


__all__ = ["pose_of_qpos", "pose_of_unit_quaternion", "rim_contact"]
