"""Closed-form inverse kinematics of the iiwa 14 over its whole redundancy.

For a flange pose and an arm angle psi the solver returns all 8 global configurations (signs of
q2, q4, q6) at once, without iteration (see :mod:`trocar.kinematics.redundancy` for the
parameterisation). Joint angles are extracted sequentially so that every returned solution
reproduces the pose to rounding error, including at the ZYZ singularities q2 = 0 and q6 = 0:

    q1 = atan2(g2 R03[1,2], g2 R03[0,2]),   q2 = g2 atan2(|(R03[0,2], R03[1,2])|, R03[2,2]),
    q3 = angle of Rz(q3) = (Rz(q1) Ry(q2))^T R03,

and the same for (q5, q6, q7) from ``R_47 = (R_03 Ry(-q4))^T R_07`` with g6, where R_03 is rebuilt
from the extracted (q1, q2, q3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError
from trocar.geometry.arrays import BoolArray, FloatArray, as_float_array
from trocar.kinematics.redundancy import GLOBAL_CONFIGURATIONS, ik_kernel


@dataclass(frozen=True, slots=True)
class IKSolution:
    """All 8 inverse-kinematics solutions of flange poses for given arm angles.

    Attributes:
        q: Joint positions [rad], shape (..., 8, 7); row k belongs to global configuration
            ``gc[k]``; NaN rows where the pose is out of reach.
        gc: Signs of (q2, q4, q6) of each row, shape (8, 3) (:data:`GLOBAL_CONFIGURATIONS`).
        within_limits: Whether row k exists and keeps every joint inside its limits,
            shape (..., 8).
        reachable: Whether the wrist centre is within reach of the shoulder, shape (...).
            Where False every row of ``q`` is NaN.
        psi: The arm angles [rad] the solutions were computed for, shape (...).
    """

    q: FloatArray
    gc: FloatArray
    within_limits: BoolArray
    reachable: BoolArray
    psi: FloatArray

    @property
    def success(self) -> BoolArray:
        """Whether at least one configuration is inside the joint limits, shape (...)."""
        return np.asarray(self.within_limits.any(axis=-1))

    def reason(self) -> str:
        """A human-readable summary of why poses have no admissible solution ("" if all do)."""
        if bool(np.all(self.success)):
            return ""
        if not bool(np.all(self.reachable)):
            return (
                "flange pose out of reach: the wrist centre is not between 0.02 m and 0.82 m"
                " from the shoulder"
            )
        return "every configuration violates a joint limit at this arm angle"


def _prepare(
    X_BE: npt.ArrayLike, psi: npt.ArrayLike
) -> tuple[FloatArray, FloatArray, tuple[int, ...]]:
    """Validated flat copies (N, 4, 4), (N,) of poses and arm angles, and their common shape."""
    X = as_float_array(X_BE, "X_BE", trailing=(4, 4))
    psi_in = as_float_array(psi, "psi", trailing=())
    try:
        shape = np.broadcast_shapes(X.shape[:-2], psi_in.shape)
    except ValueError as error:
        raise ShapeError(
            f"psi of shape {psi_in.shape} does not broadcast against X_BE of shape {X.shape}"
        ) from error
    # Writable C-contiguous copies keep the compiled kernel to a single signature.
    flat_X = np.array(np.broadcast_to(X, (*shape, 4, 4)).reshape(-1, 4, 4), order="C")
    flat_psi = np.array(np.broadcast_to(psi_in, shape).reshape(-1), order="C")
    return flat_X, flat_psi, shape


def ik(X_BE: npt.ArrayLike, psi: npt.ArrayLike = 0.0) -> IKSolution:
    """Solve the iiwa 14 inverse kinematics in closed form for all 8 global configurations.

    Args:
        X_BE: Flange poses in the base frame, shape (..., 4, 4) (rotation part orthonormal).
        psi: Arm angles [rad], broadcastable to the leading shape of ``X_BE``.

    Returns:
        An :class:`IKSolution`; ``fk(solution.q[..., k, :])`` equals ``X_BE`` for every row k
        that is not NaN.

    Raises:
        ShapeError: ``X_BE`` is not (..., 4, 4) or ``psi`` does not broadcast against it.
        NonFiniteError: An input holds NaN or infinity.
    """
    flat_X, flat_psi, shape = _prepare(X_BE, psi)
    n = flat_X.shape[0]
    q = np.empty((n, 8, 7))
    reachable = np.empty(n, dtype=np.bool_)
    within = np.empty((n, 8), dtype=np.bool_)
    ik_kernel(flat_X, flat_psi, q, reachable, within, -1)
    return IKSolution(
        q=q.reshape(*shape, 8, 7),
        gc=GLOBAL_CONFIGURATIONS,
        within_limits=within.reshape(*shape, 8),
        reachable=reachable.reshape(shape),
        psi=flat_psi.reshape(shape),
    )


#: Row of each global configuration's signs in :data:`GLOBAL_CONFIGURATIONS`.
_CONFIGURATION_INDEX = {
    tuple(row): index for index, row in enumerate(np.asarray(GLOBAL_CONFIGURATIONS).tolist())
}


def ik_configuration(X_BE: npt.ArrayLike, psi: npt.ArrayLike, gc: npt.ArrayLike) -> FloatArray:
    """The IK solution of one global configuration only (8x less work than :func:`ik`).

    Args:
        X_BE: Flange poses in the base frame, shape (..., 4, 4).
        psi: Arm angles [rad], broadcastable against the poses.
        gc: Signs of (q2, q4, q6), shape (3,), entries +-1.

    Returns:
        Joint positions [rad], shape (..., 7); NaN where the pose is out of reach. Equal to the
        matching row of ``ik(X_BE, psi).q``.

    Raises:
        ShapeError: Wrong shapes or ``gc`` entries other than +-1.
    """
    signs_in = np.asarray(gc, dtype=np.float64)
    configuration = _CONFIGURATION_INDEX.get(tuple(signs_in)) if signs_in.shape == (3,) else None
    if configuration is None:
        signs = as_float_array(gc, "gc", trailing=(3,))
        raise ShapeError(f"gc must be 3 signs +1 or -1, got {signs.tolist()}")
    # One pose and one arm angle (the RCM loop's case): the same kernel input without the
    # validation and broadcasting of _prepare, which would cost more than the solve.
    shape: tuple[int, ...]
    if (
        isinstance(X_BE, np.ndarray)
        and X_BE.shape == (4, 4)
        and X_BE.dtype == np.float64
        and isinstance(psi, float)
        and math.isfinite(psi)
        and bool(np.isfinite(X_BE).all())
    ):
        flat_X, flat_psi, shape = X_BE.reshape(1, 4, 4).copy(), np.array([psi]), ()
    else:
        flat_X, flat_psi, shape = _prepare(X_BE, psi)
    n = flat_X.shape[0]
    q = np.empty((n, 1, 7))
    ik_kernel(
        flat_X,
        flat_psi,
        q,
        np.empty(n, dtype=np.bool_),
        np.empty((n, 1), dtype=np.bool_),
        configuration,
    )
    return q.reshape(*shape, 7)
