"""Forward kinematics of the iiwa 14 from its modified DH table.

``T_{i-1,i} = RotX(alpha_{i-1}) TransZ(d_i) RotZ(q_i)`` for i = 1..7, then the flange
``T_7E = TransZ(0.126)``. All functions accept joint vectors of shape (..., 7).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.robots import iiwa14


def _constant_link_transforms() -> FloatArray:
    """``RotX(alpha_{i-1}) TransZ(d_i)`` for the seven links, shape (7, 4, 4)."""
    out = np.zeros((iiwa14.N_JOINTS, 4, 4))
    for i, (alpha, d) in enumerate(zip(iiwa14.DH_ALPHA, iiwa14.DH_D, strict=True)):
        c, s = np.cos(alpha), np.sin(alpha)
        out[i] = [[1, 0, 0, 0], [0, c, -s, -s * d], [0, s, c, c * d], [0, 0, 0, 1]]
    out.setflags(write=False)
    return out


_LINK = _constant_link_transforms()


def validate_q(q: npt.ArrayLike, name: str = "q") -> FloatArray:
    """Validate joint vectors: finite, shape (..., 7) [rad]."""
    return as_float_array(q, name, trailing=(iiwa14.N_JOINTS,))


def joint_frames(q: npt.ArrayLike) -> FloatArray:
    """Poses of DH frames 1..7 and the flange in the base frame.

    Args:
        q: Joint positions [rad], shape (..., 7).

    Returns:
        Array of shape (..., 8, 4, 4): ``X_B1 .. X_B7`` (frame i has z along joint i's axis and
        its origin on that axis) followed by the flange pose ``X_BE``.
    """
    q = validate_q(q)
    c, s = np.cos(q), np.sin(q)
    rz = np.zeros((*q.shape, 4, 4))
    rz[..., 0, 0] = c
    rz[..., 0, 1] = -s
    rz[..., 1, 0] = s
    rz[..., 1, 1] = c
    rz[..., 2, 2] = 1.0
    rz[..., 3, 3] = 1.0
    links = _LINK @ rz
    frames = np.empty((*q.shape[:-1], iiwa14.N_JOINTS + 1, 4, 4))
    frames[..., 0, :, :] = links[..., 0, :, :]
    for i in range(1, iiwa14.N_JOINTS):
        frames[..., i, :, :] = frames[..., i - 1, :, :] @ links[..., i, :, :]
    frames[..., 7, :, :] = frames[..., 6, :, :]
    frames[..., 7, :3, 3] += iiwa14.D_WF * frames[..., 6, :3, 2]
    return frames


def fk(q: npt.ArrayLike) -> FloatArray:
    """Flange poses ``X_BE`` in the base frame, shape (..., 4, 4), for joints q (..., 7) [rad]."""
    return joint_frames(q)[..., 7, :, :]
