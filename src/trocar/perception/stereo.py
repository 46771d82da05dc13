"""Stereo geometry of a thin straight object: centre-line points, their triangulation, 3-D lines.

A shaft seen in two calibrated views: in each image its pixels are binned along its fitted 2-D
line, 1 px per bin, and each bin's mean is a sub-pixel point of the image centre line. A left
point's epipolar line meets the right image's centre line in its correspondence (and the other
way round), so every bin gives one 3-D point: where its ray meets the plane through the other
camera's centre and that image's centre line (the two rays meet exactly there). The
3-D line through those points is fitted robustly: least squares (the principal direction of the
points) after the points farther than 3 scaled median absolute deviations from the line of the
previous round are dropped, three rounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.camera import Calibration, centre, projection, rays
from trocar.perception.numeric import cross3

#: Rounds of the robust 3-D line fit and the outlier cut in scaled MADs.
LINE_ROUNDS = 3
OUTLIER_MADS = 3.0


@dataclass(frozen=True)
class Line3D:
    """A fitted 3-D line.

    Attributes:
        point: A point of the line (3,) [m] (the inliers' mean).
        direction: Unit direction (3,).
        residual_m: RMS distance of the inliers from the line [m].
        inliers: Inlier count.
        outliers: Points dropped.
        extent: Smallest and largest coordinate of the inliers along the direction [m].
    """

    point: FloatArray
    direction: FloatArray
    residual_m: float
    inliers: int
    outliers: int
    extent: tuple[float, float]


def centre_points(
    pixels: npt.NDArray[np.int64], point: FloatArray, direction: FloatArray, min_count: int = 2
) -> FloatArray:
    """Sub-pixel centre-line points (n, 2) of a strip of pixels along the line (point, direction).

    Pixels are binned by their coordinate along the line (1 px bins); each bin with at least
    ``min_count`` pixels gives the mean of its pixels.
    """
    P = pixels.astype(float)
    t = (P - point) @ direction
    bins = np.floor(t - t.min()).astype(np.int64)
    count = np.bincount(bins)
    sx = np.bincount(bins, weights=P[:, 0])
    sy = np.bincount(bins, weights=P[:, 1])
    keep = count >= min_count
    return np.column_stack([sx[keep] / count[keep], sy[keep] / count[keep]])


def fit_line(points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Total least-squares line of points (n, 2), n >= 2: (mean point, unit direction).

    The direction is the principal axis of the points' 2x2 scatter, in closed form: at angle
    ``atan2(2 s_xy, s_xx - s_yy) / 2``. The mean's sums are running sums (``cumsum``): the same
    additions in the same order as ``P.sum(axis=0)``, in half its time.
    """
    P = np.asarray(points, dtype=float)
    mean = np.cumsum(P, axis=0)[-1] / len(P)
    d = P - mean
    S = d.T @ d
    angle = 0.5 * np.arctan2(2.0 * S[0, 1], S[0, 0] - S[1, 1])
    return mean, np.array([np.cos(angle), np.sin(angle)])


def robust_line_2d(points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Line through image points (n, 2) robust to outliers: (point, unit direction, inliers).

    Total least squares, then three rounds that drop the points farther than
    :data:`OUTLIER_MADS` scaled median absolute deviations (at least 0.5 px) and refit.
    """
    keep = np.ones(len(points), dtype=bool)
    for _ in range(LINE_ROUNDS + 1):
        mean, direction = fit_line(points[keep])
        distance = np.abs((points - mean) @ np.array([-direction[1], direction[0]]))
        cut = max(OUTLIER_MADS * 1.4826 * float(np.median(distance[keep])), 0.5)
        new = distance <= cut
        if new.sum() < 2 or np.array_equal(new, keep):
            break
        keep = new
    return np.asarray(mean), np.asarray(direction), keep


def _line_plane(camera: Calibration, point: FloatArray, direction: FloatArray) -> FloatArray:
    """The plane (4,) through the camera's centre and its image line ``point + s direction``.

    ``pi = P^T l`` with ``P`` the camera's projection and ``l`` the homogeneous image line: a
    world point X lies on the plane (``pi . (X, 1) = 0``) exactly when it projects onto the line.
    """
    line = cross3(np.append(point, 1.0), np.append(point + direction, 1.0))
    return np.asarray(projection(camera).T @ line)


def _ray_hits(camera: Calibration, pixels: FloatArray, plane: FloatArray) -> FloatArray:
    """Where the rays through pixels (n, 2) meet a plane (4,): world points (n, 3), NaN if none.

    A ray parallel to the plane (within 1e-9 of its unit normal) has no meeting point.
    """
    c = centre(camera)
    d = rays(camera, pixels)
    normal = plane[:3] / np.linalg.norm(plane[:3])
    offset = plane[3] / np.linalg.norm(plane[:3])
    along = d @ normal
    t = -(c @ normal + offset) / np.where(np.abs(along) < 1e-9, np.nan, along)
    return np.asarray(c + t[:, None] * d)


def axis_of_lines(
    left: Calibration,
    left_line: tuple[FloatArray, FloatArray],
    right: Calibration,
    right_line: tuple[FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray]:
    """The 3-D line (point (3,), unit direction (3,)) whose images are two lines (point, dir).

    It is where the planes through each camera's centre and its image line meet; the point is
    where the left ray through the left line's point meets the right plane (on both planes).
    """
    left_plane = _line_plane(left, *left_line)
    right_plane = _line_plane(right, *right_line)
    direction = cross3(left_plane[:3], right_plane[:3])
    direction /= np.linalg.norm(direction)
    point = _ray_hits(left, np.asarray(left_line[0])[None], right_plane)[0]
    return np.asarray(point), np.asarray(direction)


def triangulate_centre_lines(
    left: Calibration,
    right: Calibration,
    left_points: FloatArray,
    left_line: tuple[FloatArray, FloatArray],
    right_points: FloatArray,
    right_line: tuple[FloatArray, FloatArray],
) -> FloatArray:
    """3-D points (n, 3) [m] of two views' centre-line points matched through epipolar lines.

    A left point's epipolar line meets the right centre line in its correspondence; the two rays
    then meet exactly where the left ray meets the plane through the right camera's centre and the
    right centre line, which is how the point is computed (and the other way round).
    """
    from_left = _ray_hits(left, left_points, _line_plane(right, *right_line))
    from_right = _ray_hits(right, right_points, _line_plane(left, *left_line))
    points = np.vstack([from_left, from_right])
    return np.asarray(points[np.all(np.isfinite(points), axis=1)])


def _principal(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean (3,) and principal direction (3,) of points (n, 3): the scatter's top eigenvector."""
    mean = points.mean(axis=0)
    d = points - mean
    _, vectors = np.linalg.eigh(d.T @ d)
    return mean, np.asarray(vectors[:, -1])


def fit_line_3d(points: npt.ArrayLike) -> Line3D:
    """Robust 3-D line through points (n, 3) [m], n >= 2 (see the module docstring)."""
    P = np.asarray(points, dtype=float)
    keep = np.all(np.isfinite(P), axis=1)
    if keep.sum() < 2:
        raise ValueError("a 3-D line needs at least 2 finite points")
    for _ in range(LINE_ROUNDS):
        mean, direction = _principal(P[keep])
        offset = P - mean
        distance = np.linalg.norm(offset - np.outer(offset @ direction, direction), axis=1)
        mad = float(np.median(distance[keep]))
        cut = max(OUTLIER_MADS * 1.4826 * mad, 1e-9)
        new = np.all(np.isfinite(P), axis=1) & (distance <= cut)
        if new.sum() < 2 or np.array_equal(new, keep):
            break
        keep = new
    Q = P[keep]
    mean, direction = _principal(Q)
    offset = Q - mean
    along = offset @ direction
    distance = np.linalg.norm(offset - np.outer(along, direction), axis=1)
    return Line3D(
        point=mean,
        direction=direction,
        residual_m=float(np.sqrt(np.mean(distance**2))),
        inliers=int(keep.sum()),
        outliers=int(len(P) - keep.sum()),
        extent=(float(along.min()), float(along.max())),
    )


__all__ = [
    "Line3D",
    "axis_of_lines",
    "centre_points",
    "fit_line",
    "fit_line_3d",
    "robust_line_2d",
    "triangulate_centre_lines",
]
