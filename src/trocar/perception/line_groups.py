"""Image points that lie on the image of one 3-D line, reduced to two weighted points.

A group of n image points (a shaft's sub-pixel centre points, a handle edge's points) is reduced
to its robust total-least-squares line: the points farther than
:data:`~trocar.perception.stereo.OUTLIER_MADS` scaled median absolute deviations (at least
:data:`MIN_OUTLIER_PX`) from a first fit are dropped, the rest refitted; then the two points of
that line at plus and minus the RMS spread of the points along it, weighted by ``sqrt(n / 2)``,
give the same sum of squared distances from any other line as the n points, to first order
(:mod:`trocar.perception.pose_fit` fits a pose to such pairs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.perception.numeric import median
from trocar.perception.stereo import OUTLIER_MADS, fit_line

#: Least points of a line group, and the least outlier cut [px] of its line fit.
MIN_GROUP_POINTS = 10
MIN_OUTLIER_PX = 0.5
#: Second point of the shaft's axis in I used for its image line [m].
AXIS_REACH = 0.3


@dataclass(frozen=True)
class LineGroup:
    """Points of one image that lie on the image of one 3-D line fixed in I.

    Attributes:
        camera: Index of the image (0 left, 1 right).
        start_I: A point of the 3-D line in I (3,) [m].
        end_I: Another point of it (3,) [m].
        points: The image points (2, 2) [px] of the reduced group (module docstring).
        weight: Its weight ``sqrt(n / 2)``.
        scatter_px: RMS distance of its kept points from their own line [px].
    """

    camera: int
    start_I: FloatArray
    end_I: FloatArray
    points: FloatArray
    weight: float
    scatter_px: float


def line_group(
    camera: int, start_I: FloatArray, end_I: FloatArray, points: FloatArray
) -> LineGroup | None:
    """The reduced group of image points (n, 2) of a 3-D line (None if too few points).

    The line is the total-least-squares line of the points refitted once without those farther
    than :data:`OUTLIER_MADS` scaled median absolute deviations (at least
    :data:`MIN_OUTLIER_PX`) from the first fit.
    """
    if len(points) < MIN_GROUP_POINTS:
        return None
    mean, direction = fit_line(points)
    normal = np.array([-direction[1], direction[0]])
    off = (points - mean) @ normal
    distance = np.abs(off)
    keep = distance <= max(OUTLIER_MADS * 1.4826 * median(distance), MIN_OUTLIER_PX)
    if keep.sum() < MIN_GROUP_POINTS:
        return None
    kept = points[keep]
    mean, direction = fit_line(kept)
    normal = np.array([-direction[1], direction[0]])
    rel = kept - mean
    t, off = rel @ direction, rel @ normal
    # Means as sums over counts: the same operations as np.mean, without its argument handling.
    spread = float(np.sqrt((t * t).sum() / len(t)))
    two = np.empty((2, 2))
    two[0], two[1] = mean - spread * direction, mean + spread * direction
    return LineGroup(
        camera,
        np.asarray(start_I, dtype=float),
        np.asarray(end_I, dtype=float),
        two,
        float(np.sqrt(len(kept) / 2.0)),
        float(np.sqrt((off * off).sum() / len(off))),
    )


def shaft_group(camera: int, points: FloatArray) -> LineGroup | None:
    """The line group of the shaft's sub-pixel centre points (n, 2) [px]: the axis's image."""
    return line_group(camera, np.zeros(3), np.array([0.0, 0.0, AXIS_REACH]), points)


__all__ = [
    "AXIS_REACH",
    "MIN_GROUP_POINTS",
    "MIN_OUTLIER_PX",
    "LineGroup",
    "line_group",
    "shaft_group",
]
