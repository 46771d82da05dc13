"""The code band's position along a shaft's axis and the roll about it, from its two images.

With the shaft's axis (p, a) known, the band centre is
``X(s, theta) = p + s a + h (cos(theta) e1 + sin(theta) e2)`` (e1, e2 unit vectors across the
axis, h the band centre's distance from the axis). :func:`band_fit` finds s and theta that
minimise, in both images, the distance between the band blob's centre of mass and that of the
band's outer face projected (the area centroid of the projected rectangle, not the projection of
its centre: perspective draws the band's near half larger), by Gauss-Newton from the
triangulated blob centres (see :mod:`trocar.perception.pose`).
"""

from __future__ import annotations

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.perception.camera import Calibration, centre, triangulate
from trocar.perception.fit_kernels import band_centroids, camera_map
from trocar.perception.numeric import cross3
from trocar.robots import instrument

#: Band centre in I: its distance from the axis (along y_I) and its coordinate along z_I [m].
CODE_HEIGHT = float(instrument.P_I_CODE[1])
CODE_Z = float(instrument.P_I_CODE[2])
#: Gauss-Newton iterations of the band fit, and the step [m, rad] at which they stop (1 um).
BAND_ITERATIONS = 12
BAND_CONVERGED = 1e-6


def _basis(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    e1 = cross3(a, helper)
    e1 /= np.linalg.norm(e1)
    return e1, cross3(a, e1)


def quad_area(corners: FloatArray) -> float:
    """Area of a simple polygon with vertices (n, 2) in order (shoelace formula)."""
    x, y = corners[:, 0], corners[:, 1]
    return float(abs((x * np.roll(y, -1) - np.roll(x, -1) * y).sum()) / 2.0)


class Band:
    """The band's outer-face corners as a function of (s, theta) for one axis (p, a)."""

    def __init__(self, p: FloatArray, a: FloatArray) -> None:
        """The band of an instrument whose axis passes through p (3,) [m] along a (3,)."""
        self.p, self.a = p, a
        self.e1, self.e2 = _basis(a)
        self.x1, self.x2 = cross3(self.e1, a), cross3(self.e2, a)
        hx, hz = float(instrument.CODE_HALF_SIZE[0]), float(instrument.CODE_HALF_SIZE[2])
        self.signs = np.array([[-hx, -hz], [hx, -hz], [hx, hz], [-hx, hz]])

    def corners(self, x: FloatArray) -> FloatArray:
        """Corners (n, 4, 3) [m] for parameter rows x (n, 2) = (s [m], theta [rad])."""
        c, sn = np.cos(x[:, 1:2]), np.sin(x[:, 1:2])
        y = c * self.e1 + sn * self.e2
        across = c * self.x1 + sn * self.x2
        centre_ = self.p + x[:, :1] * self.a + CODE_HEIGHT * y
        return np.asarray(
            centre_[:, None, :]
            + self.signs[None, :, :1] * across[:, None, :]
            + self.signs[None, :, 1:] * self.a
        )

    def normal(self, theta: float) -> FloatArray:
        """The band's face normal (y_I) at roll parameter theta."""
        return np.asarray(np.cos(theta) * self.e1 + np.sin(theta) * self.e2)


def band_fit(
    cams: tuple[Calibration, Calibration],
    uv: tuple[FloatArray, FloatArray],
    band: Band,
    *,
    converged: float = BAND_CONVERGED,
) -> tuple[float, float, float]:
    """(s, theta, RMS reprojection error [px]) of the band centre (module docstring, step 2).

    Gauss-Newton starts from the triangulated band centre and from the band facing the left
    camera; the solution whose band faces both cameras with the smaller error wins (a band on the
    far side of the handle would be hidden).
    """
    p, a = band.p, band.a
    P0 = triangulate(cams, (uv[0][None], uv[1][None]))[0]
    s0 = float((P0 - p) @ a)
    v = P0 - p - s0 * a
    toward = centre(cams[0]) - p
    target = np.concatenate(uv)
    steps = np.array([[0.0, 0.0], [1e-7, 0.0], [0.0, 1e-7]])

    views = [camera_map(c) for c in cams]

    def residuals(x: FloatArray) -> FloatArray:
        corners = band.corners(x)
        return np.concatenate([band_centroids(corners, M, m) for M, m in views], axis=1) - target

    best: tuple[float, float, float] | None = None
    starts = (np.arctan2(v @ band.e2, v @ band.e1), np.arctan2(toward @ band.e2, toward @ band.e1))
    for start in starts:
        x = np.array([s0, start])
        for _ in range(BAND_ITERATIONS):
            r = residuals(x + steps)
            J = (r[1:] - r[0]).T / 1e-7
            step = np.linalg.lstsq(J, -r[0], rcond=None)[0]
            x = x + step
            if np.max(np.abs(step)) < converged:
                break
        y = band.normal(float(x[1]))
        centre_ = p + x[0] * a + CODE_HEIGHT * y
        if any(y @ (centre(c) - centre_) <= 0.0 for c in cams):
            continue
        rms = float(np.sqrt(np.mean(residuals(x[None])[0].reshape(2, 2) ** 2) * 2))
        if best is None or rms < best[2]:
            best = (float(x[0]), float(x[1]), rms)
        if rms < 0.5:
            break
    if best is None:
        return float("nan"), float("nan"), float("inf")
    return best


__all__ = ["CODE_HEIGHT", "CODE_Z", "Band", "band_fit", "quad_area"]
