"""The elbow-up constraint of the paper, in its two equivalent forms.

The elbow is the origin of DH frame 3, ``p_3 = p_s + d_se u`` with ``p_s = (0, 0, d_bs)`` and
``u = z_3`` the direction of the upper arm. Hence
``|p_3|^2 = d_bs^2 + d_se^2 + 2 d_bs d_se u_z``, so the distance test
``sqrt(d_bs^2 + d_se^2) <= |p_3| <= d_bs + d_se`` holds exactly when the angle test
``z_3 . z_0 >= 0`` does: the upper arm points upward.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import UnknownNameError
from trocar.geometry.arrays import BoolArray, FloatArray
from trocar.kinematics.forward import joint_frames
from trocar.robots import iiwa14

#: Lower bound of the distance test [m]: sqrt(0.36^2 + 0.42^2) = 0.5532.
ELBOW_DISTANCE_MIN = float(np.hypot(iiwa14.D_BS, iiwa14.D_SE))
#: Upper bound of the distance test [m]: 0.36 + 0.42 (always met; kept for the paper's form).
ELBOW_DISTANCE_MAX = iiwa14.D_BS + iiwa14.D_SE
# Rounding slack on the upper bound, which |p_3| reaches exactly at q2 = 0.
_ROUNDING = 1e-12


def elbow_distance(q: npt.ArrayLike) -> FloatArray:
    """Distance ``|p_3|`` [m] of the elbow from the base origin, shape (...)."""
    return np.asarray(np.linalg.norm(joint_frames(q)[..., 2, :3, 3], axis=-1))


def elbow_angle(q: npt.ArrayLike) -> FloatArray:
    """Angle [rad] between the upper arm ``z_3`` and the base z axis, in [0, pi], shape (...)."""
    z3 = joint_frames(q)[..., 2, :3, 2]
    return np.arctan2(np.hypot(z3[..., 0], z3[..., 1]), z3[..., 2])


def elbow_up(q: npt.ArrayLike, *, test: Literal["angle", "distance"] = "angle") -> BoolArray:
    """Whether configurations are elbow-up (the upper arm points upward), shape (...).

    Args:
        q: Joint positions [rad], shape (..., 7).
        test: ``"angle"``: ``elbow_angle(q) <= pi/2``; ``"distance"``:
            ``0.5532 <= elbow_distance(q) <= 0.78``. The two agree (see the module docstring).

    Raises:
        UnknownNameError: ``test`` is neither ``"angle"`` nor ``"distance"``.
    """
    if test == "angle":
        return np.asarray(elbow_angle(q) <= np.pi / 2)
    if test == "distance":
        d = elbow_distance(q)
        return np.asarray((d >= ELBOW_DISTANCE_MIN) & (d <= ELBOW_DISTANCE_MAX + _ROUNDING))
    raise UnknownNameError(f"unknown elbow-up test {test!r}; allowed: 'angle', 'distance'")
