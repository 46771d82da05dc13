"""The slip of a held instrument, sensed every tick from views kept for the whole grasp.

:func:`trocar.sim.sample.slip` of the instrument's pose in the palm frame ``X_HI`` against the
grasp's ``X_HI0`` is a few dozen small numpy operations a tick, most of them making views (rows,
columns, transposes) of the same arrays again. :class:`GripSense` makes those views once: of
MuJoCo's body poses, of the 4x4 buffers ``X_HI`` is computed in, and of the grasp reference. Each
tick then runs the same products and differences on arrays of the same shapes and layouts as
``slip(X_HI0, single.inverse(X_WH) @ X_WI)`` (the same BLAS calls), so the slip has the same bits
(a test checks it).
"""

from __future__ import annotations

import math

import numpy as np

from trocar.geometry.arrays import FloatArray


class GripSense:
    """Slip of one grasp: the instrument body against its pose in the palm frame at the grasp.

    Args:
        xpos: MuJoCo's body positions ``data.xpos`` (nbody, 3), a view kept for every tick.
        xmat: MuJoCo's body orientations ``data.xmat`` (nbody, 9), likewise.
        palm: Body id of the palm (frame H).
        instrument: Body id of the instrument (frame I).
        X_HI0: The instrument's pose in the palm frame when the grasp was made (4, 4) [m].
    """

    def __init__(
        self, xpos: FloatArray, xmat: FloatArray, palm: int, instrument: int, X_HI0: FloatArray
    ) -> None:
        """Make the views of every tick."""
        self.X_HI0 = X_HI0
        self._palm_R, self._palm_p = xmat[palm].reshape(3, 3), xpos[palm]
        self._body_R, self._body_p = xmat[instrument].reshape(3, 3), xpos[instrument]
        X_WH, X_WI, X_HW, X_HI = (np.eye(4) for _ in range(4))
        self._X_WH, self._X_WI, self._X_HW, self._X_HI = X_WH, X_WI, X_HW, X_HI
        self._WH_R, self._WH_p, self._WH_p_column = X_WH[:3, :3], X_WH[:3, 3], X_WH[:3, 3:]
        self._WI_R, self._WI_p = X_WI[:3, :3], X_WI[:3, 3]
        self._HW_R, self._HW_p = X_HW[:3, :3], X_HW[:3, 3]
        self._Rt = X_WH[:3, :3].T
        self._HI_R, self._HI_p = X_HI[:3, :3], X_HI[:3, 3]
        self._HI0_Rt, self._HI0_p = X_HI0[:3, :3].T, X_HI0[:3, 3]

    def pose(self) -> FloatArray:
        """``X_HI`` (4, 4) of the current body poses: ``single.inverse(X_WH) @ X_WI`` (a buffer)."""
        self._WH_R[...] = self._palm_R
        self._WH_p[...] = self._palm_p
        self._WI_R[...] = self._body_R
        self._WI_p[...] = self._body_p
        Rt = self._Rt
        self._HW_R[...] = Rt
        self._HW_p[...] = -(Rt @ self._WH_p_column)[:, 0]
        return np.matmul(self._X_HW, self._X_WI, out=self._X_HI)

    def slip(self) -> tuple[float, float]:
        """``slip(X_HI0, X_HI)`` of the current body poses: (position [m], rotation angle [rad])."""
        self.pose()
        dp = self._HI_p - self._HI0_p
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (self._HI0_Rt @ self._HI_R).tolist()
        # single.norm and single.rotation_distance, operation for operation.
        w0, w1, w2 = m21 - m12, m02 - m20, m10 - m01
        cos = ((m00 + m11) + m22 - 1.0) / 2.0
        angle = float(np.arctan2(math.sqrt((w0 * w0 + w1 * w1) + w2 * w2) / 2.0, cos))
        return math.sqrt(float(dp.dot(dp))), angle


__all__ = ["GripSense"]
