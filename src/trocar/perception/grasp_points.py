"""Grasp points of a segmented tool by the growing circle (the paper), and a fast equivalent.

The paper (REFERENCE section 5): a circle centred on the tool's centre of mass grows by a fixed
step until it meets the tool's contour in at least 3 points. With I1 the contour image and I2 the
circle image (both 0/1), the meeting points are the pixels where the Hadamard product
``I1 . I2`` is 1; a point closer than a Manhattan distance ``merge_px`` (3 px in the paper) to a
point already kept is merged into it (points are visited in raster order, row by row).

:func:`growing_circle` does exactly that with images. The circle image I2 of radius r is the
digital circle of the pixels whose centres lie within half a pixel of it,
``|d(x, y) - r| < 0.5`` with d the Euclidean distance from the centre pixel (the distance
transform of the image that is 0 only at the centre, computed once); r grows by ``step``.
:func:`fast_grasp_points` gets the same points without an image per step: it takes the distances
of the contour pixels only, rounds them to the circle that passes through each, and visits the
radii that hold contour pixels, nearest first (for a unit step the circles the growing circle
tries in between hold no contour pixel).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray

#: Manhattan distance under which meeting points merge [px] (the paper's 3 px).
MERGE_PX = 3


@dataclass(frozen=True)
class GraspPoints:
    """Where the growing circle met the contour.

    Attributes:
        points: Meeting points (k, 2) [px] (x = column, y = row), k >= 3 on success.
        radius: The circle's radius when they were found [px].
        success: Whether at least 3 points were found before the circle left the image.
    """

    points: npt.NDArray[np.int64]
    radius: float
    success: bool


def contour_image(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.uint8]:
    """The 0/1 image of the outer contours of a mask (1-px thick, OpenCV's border following)."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    image = np.zeros(mask.shape, dtype=np.uint8)
    cv2.drawContours(image, contours, -1, 1, thickness=1)
    return image


def merge_manhattan(
    points: npt.NDArray[np.int64], merge_px: int = MERGE_PX
) -> npt.NDArray[np.int64]:
    """Keep points (n, 2) in raster order (y, then x) unless within ``merge_px`` of a kept one."""
    order = np.lexsort((points[:, 0], points[:, 1]))
    kept: list[npt.NDArray[np.int64]] = []
    for p in points[order]:
        if all(int(np.abs(p - k).sum()) > merge_px for k in kept):
            kept.append(p)
    return np.array(kept, dtype=np.int64).reshape(-1, 2)


def _centre(centre: npt.ArrayLike) -> tuple[int, int]:
    c = np.asarray(centre, dtype=float)
    return round(float(c[0])), round(float(c[1]))


def growing_circle(
    mask: npt.NDArray[np.bool_],
    centre: npt.ArrayLike,
    *,
    step: float = 1.0,
    merge_px: int = MERGE_PX,
    min_points: int = 3,
) -> GraspPoints:
    """The paper's growing circle, with images (see the module docstring).

    Args:
        mask: The tool's segmentation (H, W).
        centre: Circle centre (x, y) [px], usually the tool's centre of mass.
        step: Radius increment [px] (the circle's radius is rounded to whole pixels).
        merge_px: Manhattan merge distance [px].
        min_points: Points needed.

    Returns:
        The points and the radius; ``success`` False if the circle grew past the image first.
    """
    I1 = contour_image(mask)
    cx, cy = _centre(centre)
    h, w = mask.shape
    seed = np.ones((h, w), dtype=np.uint8)
    if 0 <= cx < w and 0 <= cy < h:
        seed[cy, cx] = 0
        distance = cv2.distanceTransform(seed, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    else:
        yy, xx = np.mgrid[0:h, 0:w]
        distance = np.hypot(xx - cx, yy - cy).astype(np.float32)
    limit = float(np.hypot(h, w))
    r = step
    while r <= limit:
        I2 = (np.abs(distance - r) < 0.5).astype(np.uint8)
        ys, xs = np.nonzero(I1 * I2)
        if len(xs) >= min_points:
            kept = merge_manhattan(np.column_stack([xs, ys]).astype(np.int64), merge_px)
            if len(kept) >= min_points:
                return GraspPoints(kept, r, True)
        r += step
    return GraspPoints(np.zeros((0, 2), dtype=np.int64), r, False)


def fast_grasp_points(
    mask: npt.NDArray[np.bool_],
    centre: npt.ArrayLike,
    *,
    merge_px: int = MERGE_PX,
    min_points: int = 3,
) -> GraspPoints:
    """The growing circle's result (unit step) from the contour pixels' distances.

    Args:
        mask: The tool's segmentation (H, W).
        centre: Circle centre (x, y) [px].
        merge_px: Manhattan merge distance [px].
        min_points: Points needed.

    Returns:
        The points and the radius, as :func:`growing_circle` with ``step = 1``.
    """
    ys, xs = np.nonzero(contour_image(mask))
    cx, cy = _centre(centre)
    d = np.hypot(xs - cx, ys - cy)
    rings = np.floor(d + 0.5).astype(np.int64)
    points = np.column_stack([xs, ys]).astype(np.int64)
    for r in np.unique(rings):
        if r < 1:
            continue
        at = points[rings == r]
        if len(at) >= min_points:
            kept = merge_manhattan(at, merge_px)
            if len(kept) >= min_points:
                return GraspPoints(kept, float(r), True)
    return GraspPoints(np.zeros((0, 2), dtype=np.int64), float("nan"), False)


def points_distance(a: npt.NDArray[np.int64], b: npt.NDArray[np.int64]) -> FloatArray:
    """For each point of ``a`` (n, 2), the distance to the nearest point of ``b`` [px]."""
    if len(a) == 0 or len(b) == 0:
        return np.full(len(a), np.inf)
    diff = a[:, None, :].astype(float) - b[None, :, :].astype(float)
    return np.asarray(np.min(np.linalg.norm(diff, axis=2), axis=1))


__all__ = [
    "MERGE_PX",
    "GraspPoints",
    "contour_image",
    "fast_grasp_points",
    "growing_circle",
    "merge_manhattan",
    "points_distance",
]
