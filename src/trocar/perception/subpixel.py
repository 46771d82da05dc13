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
from trocar.perception.numeric import median, pixels_at

#: Largest difference [levels] between the background pixels two and three pixels outside an
#: edge for the row to be read (the table's shading changes a level or two over a pixel).
FLAT_LEVELS = 12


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
    img = image if steep else image.transpose(1, 0, 2)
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
    width = img.shape[1]
    run = hi - lo + 1
    # A run with a gap, or much wider than the strip's median run, holds another object's pixels.
    whole = (run == count) & (run <= 1.5 * median(run) + 1)
    ok = whole & (lo >= 3) & (hi <= width - 4) & (hi - lo >= 2)
    rows, lo, hi = rows[ok], lo[ok], hi[ok]
    if len(rows) == 0:
        return np.zeros((0, 2))
    # The colours of the ten pixels each row reads: lo - 3 .. lo + 1 and hi - 1 .. hi + 3;
    # column k of v_lo is pixel lo + offsets[k] (of v_hi: hi - offsets[k]). Both edges are read
    # at once: the first n rows of ``raw`` are the lo edge's, the other n the hi edge's.
    offsets = np.array([-3, -2, -1, 0, 1])
    n = len(rows)
    along_idx = np.broadcast_to(np.concatenate([rows, rows])[:, None], (2 * n, len(offsets)))
    across_idx = np.concatenate([lo[:, None] + offsets, hi[:, None] - offsets])
    raw = (
        pixels_at(image, along_idx, across_idx)
        if steep
        else pixels_at(image, across_idx, along_idx)
    )
    # The background two and three pixels out must be one flat colour (the table): where another
    # object's edge lies there (a neighbour's shaft close by, a finger), the row is not read.
    flat_both = _flat(raw[:, 0], raw[:, 1])
    flat = flat_both[:n] & flat_both[n:]
    v = raw[:, 1:].astype(np.float32)

    def coverage(v: npt.NDArray[np.float32]) -> FloatArray:
        """The coverages (n, 2) of the pixels one and two outside the edge (columns 2 and 1)."""
        c_in, c_out = v[:, 3], v[:, 0]
        span = c_in - c_out
        norm = (span * span).sum(axis=1)
        # No contrast between the strip and its background (< 10 levels): no edge to read.
        norm = np.where(norm < 100.0, np.nan, norm)
        dot = ((v[:, 1:3] - c_out[:, None]) * span[:, None]).sum(axis=2)
        return np.asarray(np.clip(dot / norm[:, None], 0.0, 1.0))

    a_both = coverage(v)
    a_lo, a_hi = a_both[:n], a_both[n:]
    left = lo + 0.5 - a_lo[:, 1] - a_lo[:, 0]
    right = hi - 0.5 + a_hi[:, 1] + a_hi[:, 0]
    mid = (left + right) / 2.0
    keep = np.isfinite(mid) & flat
    points = np.column_stack([mid, rows]) if steep else np.column_stack([rows, mid])
    # Rows that cross an end of the strip (the tip's end face, the cut at the handle) are not
    # bounded by its two sides: drop a run's length of them at each end.
    t = np.where(keep[:, None], points, 0.0) @ direction
    trim = median(hi - lo + 1) + 2.0
    keep &= (t > t[keep].min() + trim) & (t < t[keep].max() - trim) if keep.any() else keep
    return np.asarray(points[keep], dtype=float)


def _flat(a: npt.NDArray[np.uint8], b: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """Whether two rows of colours (n, 3) agree within :data:`FLAT_LEVELS` in every channel."""
    return np.asarray(np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=1) <= FLAT_LEVELS)


__all__ = ["FLAT_LEVELS", "edge_centre_points"]
