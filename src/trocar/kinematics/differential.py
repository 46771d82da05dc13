"""Jacobian, manipulability and dexterity of the iiwa 14 (compiled kernels, batched wrappers).

The geometric Jacobian at the flange origin in the base frame has column i
``[z_i x (p_E - p_i); z_i]`` with ``z_i``, ``p_i`` the axis and origin of DH frame i.
Yoshikawa's manipulability is ``M = sqrt(det(J J^T))``; the thesis' joint-limit measure is

    L_q = 1 - exp(-k prod_i (q_i - qmin_i)(qmax_i - q_i) / (qmax_i - qmin_i)^2),

and the dexterity ``D = L_q M``. ``det(J J^T)`` is taken from a Cholesky factorisation, which is
exact to rounding away from singularities (relative error about 1e-16 / M^2 near them).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.kinematics.forward import flat_q, frames_into
from trocar.robots import iiwa14

_Q_MIN, _Q_MAX = iiwa14.Q_MIN, iiwa14.Q_MAX

#: Default gain k of the joint-limit measure L_q: a configuration with every joint a quarter of
#: its range from a limit has L_q = 1 - exp(-0.8) = 0.55; one at mid-range has L_q = 0.998.
JOINT_LIMIT_GAIN = 1e5


@compiled
def jacobian_into(q: FloatArray, J: FloatArray, frames: FloatArray) -> None:
    """Write the 6 x 7 flange Jacobian of one configuration q (7,) into J (6, 7).

    ``frames`` (8, 4, 4) is scratch space for :func:`~trocar.kinematics.forward.frames_into`.
    """
    frames_into(q, frames)
    e0, e1, e2 = frames[7, 0, 3], frames[7, 1, 3], frames[7, 2, 3]
    for i in range(7):
        z0, z1, z2 = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        d0, d1, d2 = e0 - frames[i, 0, 3], e1 - frames[i, 1, 3], e2 - frames[i, 2, 3]
        J[0, i] = z1 * d2 - z2 * d1
        J[1, i] = z2 * d0 - z0 * d2
        J[2, i] = z0 * d1 - z1 * d0
        J[3, i], J[4, i], J[5, i] = z0, z1, z2


@compiled
def manipulability_of(J: FloatArray) -> float:
    """``sqrt(det(J J^T))`` of one 6 x 7 Jacobian by Cholesky (0 where J J^T is singular)."""
    A = np.empty((6, 6))
    for r in range(6):
        for c in range(r + 1):
            acc = 0.0
            for k in range(7):
                acc += J[r, k] * J[c, k]
            A[r, c] = acc
    det_sqrt = 1.0
    for c in range(6):
        diag = A[c, c]
        for k in range(c):
            diag -= A[c, k] * A[c, k]
        if diag <= 0.0:
            return 0.0
        pivot = math.sqrt(diag)
        A[c, c] = pivot
        det_sqrt *= pivot
        for r in range(c + 1, 6):
            acc = A[r, c]
            for k in range(c):
                acc -= A[r, k] * A[c, k]
            A[r, c] = acc / pivot
    return det_sqrt


@compiled
def joint_limit_measure_of(q: FloatArray, gain: float) -> float:
    """The thesis' joint-limit measure ``L_q`` of one configuration (7,)."""
    product = 1.0
    for i in range(7):
        span = _Q_MAX[i] - _Q_MIN[i]
        product *= max(0.0, (q[i] - _Q_MIN[i]) * (_Q_MAX[i] - q[i])) / (span * span)
    return 1.0 - math.exp(-gain * product)


@compiled
def _jacobian_kernel(q: FloatArray, out: FloatArray) -> None:
    frames = np.empty((8, 4, 4))
    for n in range(q.shape[0]):
        jacobian_into(q[n], out[n], frames)


@compiled
def _measures_kernel(q: FloatArray, gain: float, manip: FloatArray, limits: FloatArray) -> None:
    J = np.empty((6, 7))
    frames = np.empty((8, 4, 4))
    for n in range(q.shape[0]):
        jacobian_into(q[n], J, frames)
        manip[n] = manipulability_of(J)
        limits[n] = joint_limit_measure_of(q[n], gain)


def jacobian(q: npt.ArrayLike) -> FloatArray:
    """Geometric Jacobian at the flange origin in the base frame, shape (..., 6, 7).

    Rows 0-2 map joint rates to the flange's linear velocity [m/s], rows 3-5 to its angular
    velocity [rad/s].
    """
    flat, shape = flat_q(q)
    out = np.empty((flat.shape[0], 6, 7))
    _jacobian_kernel(flat, out)
    return out.reshape(*shape, 6, 7)


def _measures(q: npt.ArrayLike, gain: float) -> tuple[FloatArray, FloatArray]:
    flat, shape = flat_q(q)
    manip = np.empty(flat.shape[0])
    limits = np.empty(flat.shape[0])
    _measures_kernel(flat, gain, manip, limits)
    return manip.reshape(shape), limits.reshape(shape)


def manipulability(q: npt.ArrayLike) -> FloatArray:
    """Yoshikawa manipulability ``sqrt(det(J J^T))`` of the flange Jacobian, shape (...)."""
    return _measures(q, JOINT_LIMIT_GAIN)[0]


def joint_limit_measure(q: npt.ArrayLike, *, gain: float = JOINT_LIMIT_GAIN) -> FloatArray:
    """Joint-limit measure ``L_q`` in [0, 1) (1 far from every limit, 0 at one), shape (...)."""
    return _measures(q, gain)[1]


def dexterity(q: npt.ArrayLike, *, gain: float = JOINT_LIMIT_GAIN) -> FloatArray:
    """Dexterity ``D = L_q M``: manipulability weighted by the joint-limit measure, shape (...)."""
    manip, limits = _measures(q, gain)
    return np.asarray(manip * limits)
