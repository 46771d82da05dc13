"""Forward kinematics of the iiwa 14 from its modified DH table.

``T_{i-1,i} = RotX(alpha_{i-1}) TransZ(d_i) RotZ(q_i)`` for i = 1..7, then the flange
``T_7E = TransZ(0.126)``. All functions accept joint vectors of shape (..., 7).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.kinematics.compiled import compiled
from trocar.robots import iiwa14

_ALPHA = iiwa14.DH_ALPHA
_D = iiwa14.DH_D
_D_WF = iiwa14.D_WF


@compiled
def frames_into(q: FloatArray, out: FloatArray) -> None:
    """Write DH frames 1..7 and the flange of one configuration q (7,) into out (8, 4, 4).

    Frame i is frame i-1 times ``RotX(alpha_{i-1}) TransZ(d_i) RotZ(q_i)``, expanded by hand:
    the new origin is ``p + d_i (R RotX(alpha) e_z)`` and the new axes are
    ``R RotX(alpha) RotZ(q)``.
    """
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(7):
        ca, sa = math.cos(_ALPHA[i]), math.sin(_ALPHA[i])
        # Columns y' = R (0, ca, sa) and z' = R (0, -sa, ca) of R RotX(alpha).
        y0, y1, y2 = ca * r01 + sa * r02, ca * r11 + sa * r12, ca * r21 + sa * r22
        z0, z1, z2 = -sa * r01 + ca * r02, -sa * r11 + ca * r12, -sa * r21 + ca * r22
        px, py, pz = px + _D[i] * z0, py + _D[i] * z1, pz + _D[i] * z2
        cq, sq = math.cos(q[i]), math.sin(q[i])
        x0, x1, x2 = r00, r10, r20
        r00, r10, r20 = cq * x0 + sq * y0, cq * x1 + sq * y1, cq * x2 + sq * y2
        r01, r11, r21 = -sq * x0 + cq * y0, -sq * x1 + cq * y1, -sq * x2 + cq * y2
        r02, r12, r22 = z0, z1, z2
        F = out[i]
        F[0, 0], F[0, 1], F[0, 2], F[0, 3] = r00, r01, r02, px
        F[1, 0], F[1, 1], F[1, 2], F[1, 3] = r10, r11, r12, py
        F[2, 0], F[2, 1], F[2, 2], F[2, 3] = r20, r21, r22, pz
        F[3, 0], F[3, 1], F[3, 2], F[3, 3] = 0.0, 0.0, 0.0, 1.0
    out[7, :, :] = out[6, :, :]
    out[7, 0, 3] = px + _D_WF * r02
    out[7, 1, 3] = py + _D_WF * r12
    out[7, 2, 3] = pz + _D_WF * r22


@compiled
def _frames_kernel(q: FloatArray, out: FloatArray) -> None:
    for n in range(q.shape[0]):
        frames_into(q[n], out[n])


@compiled
def _fk_kernel(q: FloatArray, out: FloatArray) -> None:
    frames = np.empty((8, 4, 4))
    for n in range(q.shape[0]):
        frames_into(q[n], frames)
        out[n, :, :] = frames[7]


def validate_q(q: npt.ArrayLike, name: str = "q") -> FloatArray:
    """Validate joint vectors: finite, shape (..., 7) [rad]."""
    return as_float_array(q, name, trailing=(iiwa14.N_JOINTS,))


def flat_q(q: npt.ArrayLike) -> tuple[FloatArray, tuple[int, ...]]:
    """Validated joint vectors as a C-contiguous (N, 7) copy, and their leading shape."""
    arr = validate_q(q)
    return np.array(arr.reshape(-1, 7), order="C"), arr.shape[:-1]


def joint_frames(q: npt.ArrayLike) -> FloatArray:
    """Poses of DH frames 1..7 and the flange in the base frame.

    Args:
        q: Joint positions [rad], shape (..., 7).

    Returns:
        Array of shape (..., 8, 4, 4): ``X_B1 .. X_B7`` (frame i has z along joint i's axis and
        its origin on that axis) followed by the flange pose ``X_BE``.
    """
    flat, shape = flat_q(q)
    out = np.empty((flat.shape[0], 8, 4, 4))
    _frames_kernel(flat, out)
    return out.reshape(*shape, 8, 4, 4)


def fk(q: npt.ArrayLike) -> FloatArray:
    """Flange poses ``X_BE`` in the base frame, shape (..., 4, 4), for joints q (..., 7) [rad]."""
    flat, shape = flat_q(q)
    out = np.empty((flat.shape[0], 4, 4))
    _fk_kernel(flat, out)
    return out.reshape(*shape, 4, 4)
