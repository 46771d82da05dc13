"""Fulcrum and tool frames, and the transform chain from a tip pose to the flange target.

Frames: W world, B robot base, E flange, F fulcrum (trocar point; z is the
outward normal of the body surface, so the body interior is ``z_F < 0``), T instrument tip with
``z_T`` along the shaft toward the tip.

**Pole-free tool frame.** The paper puts a tool point B outside the body in spherical
coordinates about the fulcrum, ``p_B = rho r_hat(a, b)``, with the right-handed frame
``[theta_hat, phi_hat, r_hat]`` (:func:`spherical_frame`). That frame spins about its own axis
as the shaft passes the port axis (b = 0): it is undefined there, which the original code dodged
by offsetting a coordinate by 1e-6. trocar instead builds the tool rotation from the shaft
direction ``d`` (unit, toward the tip) by the minimal rotation that takes the port axis ``-z_F``
onto ``d``, applied to the insertion frame ``R_0 = RotX(pi)`` (``x_T = x_F``, ``z_T = -z_F``),
then a roll about the shaft:

    R_FT(d, roll) = Swing(-z_F -> d) R_0 RotZ(roll),
    Swing(u -> d) = I + [k]x + [k]x^2 / (1 + u . d),  k = u x d.

This is smooth for every direction into the body (it is singular only for ``d = +z_F``, a shaft
pointing out of the body). The paper's frame, flipped to point into the body, is this frame with
``roll = -a`` (the azimuth), which shows where its discontinuity comes from.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.se3 import invert_pose, make_pose
from trocar.geometry.so3 import rot_x, rot_z, skew

#: Tool rotation in {F} at the insertion pose: shaft along -z_F, x_T = x_F.
R_F_INSERTION = rot_x(np.pi)
R_F_INSERTION.setflags(write=False)


class DirectionError(TrocarError, ValueError):
    """A shaft direction is zero or points out of the body."""


def unit(v: npt.ArrayLike, name: str) -> FloatArray:
    """Normalise vectors (..., 3); raise if one is (numerically) zero."""
    v = as_float_array(v, name, trailing=(3,))
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise DirectionError(f"{name} must be a nonzero vector, got a norm below 1e-12")
    return np.asarray(v / norm)


def swing(u: npt.ArrayLike, d: npt.ArrayLike) -> FloatArray:
    """Minimal rotation taking unit vector ``u`` onto unit vector ``d``, shape (..., 3, 3).

    ``I + [k]x + [k]x^2 / (1 + u . d)`` with ``k = u x d``: exact, smooth, and free of any
    normalisation of ``k`` (so ``u = d`` gives I exactly). Undefined for ``d = -u``.

    Raises:
        DirectionError: ``d`` is (within 1e-9) opposite to ``u``.
    """
    u = np.asarray(u, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    c = np.einsum("...i,...i->...", u, d)
    if np.any(c <= -1.0 + 1e-9):
        raise DirectionError("the swing rotation is undefined for opposite directions")
    K = skew(np.cross(u, d))
    return np.asarray(np.eye(3) + K + (K @ K) / (1.0 + c)[..., None, None])


def tool_rotation(direction_F: npt.ArrayLike, roll: npt.ArrayLike = 0.0) -> FloatArray:
    """Pole-free tool rotation ``R_FT`` for shaft directions in {F} (toward the tip) and rolls.

    Args:
        direction_F: Shaft directions (..., 3) in {F}, toward the tip; normalised here. Must point
            into the body half-space side, not along ``+z_F``.
        roll: Rotation about the shaft [rad], measured from the swing frame (see module doc).

    Returns:
        Rotations (..., 3, 3) with third column equal to the unit direction.

    Raises:
        DirectionError: A direction is zero or points straight out of the body (``+z_F``).
    """
    d = unit(direction_F, "direction_F")
    try:
        S = swing(np.array([0.0, 0.0, -1.0]), d)
    except DirectionError as error:
        raise DirectionError(
            "direction_F points out of the body along +z_F; the shaft must enter the port"
        ) from error
    return np.asarray(S @ R_F_INSERTION @ rot_z(roll))


def spherical_frame(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """The paper's right-handed frame ``[theta_hat, phi_hat, r_hat]`` at azimuth a, polar b [rad].

    ``r_hat = (sin b cos a, sin b sin a, cos b)``, ``theta_hat = (cos b cos a, cos b sin a,
    -sin b)``, ``phi_hat = (-sin a, cos a, 0)``; equal to ``RotZ(a) RotY(b)``. It is undefined
    (depends on a) at the pole b = 0: use :func:`tool_rotation` for motion through the port axis.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    theta = np.stack([cb * ca, cb * sa, -sb], axis=-1)
    phi = np.stack([-sa, ca, np.zeros_like(ca)], axis=-1)
    r = np.stack([sb * ca, sb * sa, cb], axis=-1)
    return np.stack([theta, phi, r], axis=-1)


def spherical_coordinates(p_F: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Spherical coordinates ``(rho, a, b)`` of points in {F}: distance [m], azimuth, polar."""
    p = as_float_array(p_F, "p_F", trailing=(3,))
    rho = np.linalg.norm(p, axis=-1)
    a = np.arctan2(p[..., 1], p[..., 0])
    b = np.arctan2(np.hypot(p[..., 0], p[..., 1]), p[..., 2])
    return np.asarray(rho), np.asarray(a), np.asarray(b)


def tool_in_flange(p_E_tip: npt.ArrayLike, d_E: npt.ArrayLike) -> FloatArray:
    """Pose ``X_ET`` of the tip frame in the flange frame from the instrument geometry.

    Args:
        p_E_tip: Tip point in the flange frame [m], shape (3,).
        d_E: Shaft direction toward the tip in the flange frame, shape (3,).

    Returns:
        ``X_ET`` (4, 4): origin at the tip, ``z_T = d_E``, and ``x_T`` the minimal rotation of the
        flange's axes that takes ``z_E`` onto ``d_E`` (for ``d_E = z_E``: ``x_T = x_E``; for
        ``d_E = -z_E``: ``RotX(pi)``). The choice only fixes what roll = 0 means.
    """
    p = as_float_array(p_E_tip, "p_E_tip", trailing=(3,))
    d = unit(d_E, "d_E")
    z = np.array([0.0, 0.0, 1.0])
    flip = rot_x(np.pi)
    R = swing(z, d) if d @ z >= 0.0 else flip @ swing(z, flip.T @ d)
    return make_pose(R, p)


def flange_target(
    X_WF: npt.ArrayLike,
    p_F_tip: npt.ArrayLike,
    R_FT: npt.ArrayLike,
    X_ET: npt.ArrayLike,
    X_WB: npt.ArrayLike,
) -> FloatArray:
    """The transform chain of the paper: ``X_BE = X_WB^-1 X_WF X_FT X_ET^-1``.

    Args:
        X_WF: Fulcrum (port) pose in the world, (4, 4).
        p_F_tip: Tip positions in {F} [m], (..., 3).
        R_FT: Tool rotations in {F}, (..., 3, 3).
        X_ET: Tip frame in the flange frame, (4, 4).
        X_WB: Robot base pose in the world, (4, 4).

    Returns:
        Flange targets ``X_BE`` in the base frame, (..., 4, 4).
    """
    X_FT = make_pose(R_FT, p_F_tip)
    chain = invert_pose(X_WB) @ np.asarray(X_WF, dtype=np.float64)
    return np.asarray(chain @ X_FT @ invert_pose(X_ET))
