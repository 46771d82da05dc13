"""Sub-pixel centre line of a thin strip (a shaft) from the anti-aliased edges of its image.

The renderer's multisampling blends an edge pixel's colour with the background's in proportion to
the part of the pixel the object covers: ``p = alpha c_in + (1 - alpha) c_out``. The coverage
``alpha`` is the projection of the pixel's colour (R, G, B) on the segment from the local
background ``c_out`` (two pixels outside the strip) to the strip's own colour next to that edge
``c_in`` (one pixel inside): ``alpha = (p - c_out) . (c_in - c_out) / |c_in - c_out|^2``. All
three channels count, weighted by their contrast: against the table the red and green channels
dominate, and those barely change with the cylinder's shading or its specular highlight (unlike
the blue channel, which clips in bright light), so the shading does not bias the edges.
Along each image row (for a strip steeper than 45 deg; columns otherwise) the strip's mask runs
from pixel ``i0`` to ``i1``; the left edge lies at ``i0 + 0.5 - alpha(i0) - alpha(i0 - 1)`` and
the right one at ``i1 - 0.5 + alpha(i1) + alpha(i1 + 1)``; the centre point is their midpoint.

The multisampling quantises the coverage of an edge that runs along a pixel axis (4 samples: in
quarters of a pixel), and then every row has the same error: a shaft within a degree of an image
axis is located less well than a slanted one (``trocar bench vision`` reports it).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.edge_kernels import strip_rows
from trocar.perception.numeric import median

#: Largest difference [levels] between the background pixels two and three pixels outside an
#: edge for the row to be read (the table's shading changes a level or two over a pixel).
FLAT_LEVELS = 12
#: Least squared colour difference [levels^2] between a strip and its background for an edge to
#: be read (10 levels).
MIN_NORM = 100.0


def edge_centre_points(
    image: npt.NDArray[np.uint8], pixels: npt.NDArray[np.int64], direction: FloatArray
) -> FloatArray:
    """Sub-pixel centre points (n, 2) [px] of a strip's pixels (m, 2), one per row or column.

    Only the few pixels each edge reads are looked at (no whole-image pass).

    Args:
        image: The RGB image (H, W, 3) uint8.
        pixels: The strip's pixels (x, y).
        direction: The strip's unit direction in the image.

    Returns:
        One point per row (strips steeper than 45 deg) or column, where the run of pixels is
        whole (no gap, at most 1.5 times the median run plus a pixel, its neighbours inside the
        image), less a median run's length (plus 2 px) at each end of the strip.
    """
    if len(pixels) == 0:
        return np.zeros((0, 2))
    steep = abs(direction[1]) >= abs(direction[0])
    # Work in (along, across) = (row, column) for a steep strip, (column, row) otherwise.
    along, across = (pixels[:, 1], pixels[:, 0]) if steep else (pixels[:, 0], pixels[:, 1])
    # Group the pixels by row (the order within a row does not matter): the pixels of a mask
    # (cv2.findNonZero) come row by row already; a stable sort of the column index otherwise.
    if len(along) > 1 and not bool(np.all(along[1:] >= along[:-1])):
        order = np.argsort(along, kind="stable")
        along, across = along[order], across[order]
    change = np.empty(len(along), dtype=bool)
    change[0] = True
    np.not_equal(along[1:], along[:-1], out=change[1:])
    starts = np.flatnonzero(change)
    rows = along[starts]
    lo = np.minimum.reduceat(across, starts)
    hi = np.maximum.reduceat(across, starts)
    count = np.empty_like(starts)
    count[:-1] = starts[1:] - starts[:-1]
    count[-1] = len(along) - starts[-1]
    width = image.shape[1] if steep else image.shape[0]
    run = hi - lo + 1
    # A run with a gap, or much wider than the strip's median run, holds another object's pixels.
    whole = (run == count) & (run <= 1.5 * median(run) + 1)
    ok = whole & (lo >= 3) & (hi <= width - 4) & (hi - lo >= 2)
    rows, lo, hi = rows[ok], lo[ok], hi[ok]
    if len(rows) == 0:
        return np.zeros((0, 2))
    # Each row reads ten pixels: lo - 3 .. lo + 1 and hi - 1 .. hi + 3 (compiled, one pass).
    mid, flat = strip_rows(image, steep, rows, lo, hi, FLAT_LEVELS, MIN_NORM)
    keep = np.isfinite(mid) & flat
    points = np.column_stack([mid, rows]) if steep else np.column_stack([rows, mid])
    # Rows that cross an end of the strip (the tip's end face, the cut at the handle) are not
    # bounded by its two sides: drop a run's length of them at each end.
    t = np.where(keep[:, None], points, 0.0) @ direction
    trim = median(hi - lo + 1) + 2.0
    keep &= (t > t[keep].min() + trim) & (t < t[keep].max() - trim) if keep.any() else keep
    return np.asarray(points[keep], dtype=float)


__all__ = ["FLAT_LEVELS", "edge_centre_points"]
