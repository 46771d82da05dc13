"""Calibrated pinhole cameras as perception sees them, and two-view geometry.

Perception takes images and calibrations only: a :class:`Calibration` is anything with the
intrinsics ``K`` (3, 3) [px], the pose ``X_WC`` (4, 4) [m] of the camera in the world in OpenCV
axes (x right, y down, z forward) and the image size. ``trocar.sim.render.CameraModel`` is one;
:class:`PinholeCamera` is a plain one. Pixel (0, 0) is the centre of the top-left pixel.

Triangulation is the linear (DLT) method of Hartley and Zisserman (Multiple View Geometry,
section 12.2): for views P_k and pixels x_k, the world point X minimises
``sum_k |x_k x (P_k X)|^2`` over points ``X = (x, y, z, 1)`` (the inhomogeneous form: a 3x3
linear system per point, solved for all points at once), here on normalised image coordinates,
which makes it well conditioned. Pixels that correspond exactly (on each other's epipolar
lines) give the exact point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray


class Calibration(Protocol):
    """What perception needs to know of a camera (``trocar.sim.render.CameraModel`` has it)."""

    @property
    def K(self) -> FloatArray:
        """Intrinsic matrix (3, 3) [px]."""

    @property
    def X_WC(self) -> FloatArray:
        """Camera pose in the world (4, 4) [m], OpenCV axes."""

    @property
    def width(self) -> int:
        """Image width [px]."""

    @property
    def height(self) -> int:
        """Image height [px]."""


@dataclass(frozen=True)
class PinholeCamera:
    """A plain :class:`Calibration` (for tests and callers without the simulator)."""

    K: FloatArray
    X_WC: FloatArray
    width: int
    height: int


def projection(camera: Calibration) -> FloatArray:
    """The 3x4 matrix ``K [R_CW | p_CW]`` that maps homogeneous world points to pixels."""
    R, p = camera.X_WC[:3, :3], camera.X_WC[:3, 3]
    return np.asarray(camera.K @ np.hstack([R.T, (-R.T @ p)[:, None]]), dtype=float)


def project(camera: Calibration, points_W: npt.ArrayLike) -> FloatArray:
    """Pixel coordinates (N, 2) of world points (N, 3) [m]; points behind the camera are NaN."""
    P = np.atleast_2d(np.asarray(points_W, dtype=float))
    R, p = camera.X_WC[:3, :3], camera.X_WC[:3, 3]
    P_C = (P - p) @ R
    uv = np.full((len(P), 2), np.nan)
    ahead = P_C[:, 2] > 0.0
    uvw = P_C[ahead] @ np.asarray(camera.K).T
    uv[ahead] = uvw[:, :2] / uvw[:, 2:3]
    return uv


def rays(camera: Calibration, uv: npt.ArrayLike) -> FloatArray:
    """Unit directions (N, 3) in the world of the rays through pixels (N, 2)."""
    pix = np.atleast_2d(np.asarray(uv, dtype=float))
    h = np.column_stack([pix, np.ones(len(pix))])
    d_C = np.linalg.solve(np.asarray(camera.K), h.T).T
    d_W = d_C @ camera.X_WC[:3, :3].T
    return np.asarray(d_W / np.linalg.norm(d_W, axis=1, keepdims=True))


def centre(camera: Calibration) -> FloatArray:
    """The camera's optical centre in the world (3,) [m]."""
    return np.array(camera.X_WC[:3, 3], dtype=float)


def fundamental(left: Calibration, right: Calibration) -> FloatArray:
    """Fundamental matrix F (3, 3) with ``x_R^T F x_L = 0`` for corresponding pixels."""
    X_RL = np.linalg.inv(right.X_WC) @ left.X_WC
    R, t = X_RL[:3, :3], X_RL[:3, 3]
    tx = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    E = tx @ R
    F = np.linalg.inv(right.K).T @ E @ np.linalg.inv(left.K)
    return np.asarray(F / np.linalg.norm(F))


def triangulate(cameras: tuple[Calibration, ...], pixels: tuple[npt.ArrayLike, ...]) -> FloatArray:
    """World points (N, 3) [m] seen at ``pixels[k]`` (N, 2) in ``cameras[k]`` (linear DLT).

    Args:
        cameras: Two or more calibrated views.
        pixels: One (N, 2) array of pixel coordinates per view, row i the same point.

    Returns:
        The points (N, 3) [m].
    """
    rows = []
    for camera, uv in zip(cameras, pixels, strict=True):
        pix = np.atleast_2d(np.asarray(uv, dtype=float))
        K = np.asarray(camera.K)
        # Normalised coordinates K^-1 (u, v, 1) of an upper-triangular K, in closed form.
        xn = (pix[:, 0:1] - K[0, 2] - K[0, 1] * (pix[:, 1:2] - K[1, 2]) / K[1, 1]) / K[0, 0]
        yn = (pix[:, 1:2] - K[1, 2]) / K[1, 1]
        R, p = camera.X_WC[:3, :3], camera.X_WC[:3, 3]
        P = np.hstack([R.T, (-R.T @ p)[:, None]])  # normalised camera
        rows.append(xn * P[2] - P[0])
        rows.append(yn * P[2] - P[1])
    A = np.stack(rows, axis=1)  # (N, 2 views, 4)
    # The point with X_4 = 1 that minimises |A X|: the 3x3 normal equations, batched.
    B, b = A[:, :, :3], -A[:, :, 3]
    BtB = np.einsum("nki,nkj->nij", B, B)
    Btb = np.einsum("nki,nk->ni", B, b)
    return np.asarray(np.linalg.solve(BtB, Btb[..., None])[..., 0])


def epipolar_lines(F: FloatArray, uv_left: npt.ArrayLike) -> FloatArray:
    """Lines (N, 3) ``a u + b v + c = 0`` in the right image of left pixels (N, 2), (a, b) unit."""
    pix = np.atleast_2d(np.asarray(uv_left, dtype=float))
    lines = np.column_stack([pix, np.ones(len(pix))]) @ F.T
    return np.asarray(lines / np.linalg.norm(lines[:, :2], axis=1, keepdims=True))


__all__ = [
    "Calibration",
    "PinholeCamera",
    "centre",
    "epipolar_lines",
    "fundamental",
    "project",
    "projection",
    "rays",
    "triangulate",
]
