"""The four corners of an instrument's handle in an image: the point features of visual servoing.

From the binary mask of one instrument (handle and shaft) the handle is what survives a
morphological opening by a disk of :data:`OPENING_FRACTION` times the mask's largest inscribed
radius (the thin shaft does not, whatever the scale: it is about a tenth of the handle's width).
The corners are those of the smallest rectangle around the largest surviving blob
(``cv2.minAreaRect``), refined to sub-pixel by a line fitted to each side's contour points
(moved out half a pixel: the contour runs through the centres of the boundary pixels): seen from
above, the outline of the handle's top face.

They are returned in a fixed order relative to the shaft's image direction ``d`` (toward the tip)
and its normal ``n = (-d_y, d_x)``: back-minus, back-plus, front-minus, front-plus, where back/front
is the sign of ``(c - centre) . d`` and minus/plus that of ``(c - centre) . n``. The same rule
orders the projections of the model's top-face corners, so seen and wanted points pair up.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

#: Radius of the opening disk as a fraction of the mask's largest inscribed radius.
OPENING_FRACTION = 0.4
#: Middle fraction of each side whose contour points give the side's line.
SIDE_FRACTION = 0.8
#: Smallest handle blob accepted [px^2].
MIN_AREA_PX = 50.0


def corner_order(corners: npt.ArrayLike, direction: npt.ArrayLike) -> npt.NDArray[np.intp]:
    """Indices (4,) that put four points (4, 2) [px] in the order of the module docstring."""
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    r = c - c.mean(axis=0)
    along, across = r @ d, r @ n
    back = np.argsort(along)[:2]
    front = np.argsort(along)[2:]
    out: list[int] = []
    for pair in (back, front):
        out.extend(pair[np.argsort(across[pair])].tolist())
    return np.asarray(out, dtype=np.intp)


def order_corners(corners: npt.ArrayLike, direction: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Four points (4, 2) [px] in the order of the module docstring for image direction (2,)."""
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    return c[corner_order(c, direction)]


def handle_corners(
    mask: npt.NDArray[np.bool_], direction: npt.ArrayLike, *, with_shaft: bool = True
) -> npt.NDArray[np.float64] | None:
    """The handle's four corners (4, 2) [px] in a mask of one instrument, or None if none found.

    Args:
        mask: The instrument's pixels (H, W).
        direction: The shaft's direction in the image (2,) [px], toward the tip.
        with_shaft: Whether the mask holds the shaft too (it is then opened away, see the module
            docstring); False for a mask of the handle alone.
    """
    m = np.asarray(mask, dtype=np.uint8)
    if m.sum() < MIN_AREA_PX:
        return None
    if with_shaft:
        m = _without_shaft(m)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    blob = max(contours, key=cv2.contourArea)
    if cv2.contourArea(blob) < MIN_AREA_PX:
        return None
    if not np.all(np.isfinite(direction)) or not np.any(np.asarray(direction) != 0.0):
        return None
    box = np.asarray(cv2.boxPoints(cv2.minAreaRect(blob)), dtype=np.float64)
    points = np.asarray(blob.reshape(-1, 2), dtype=np.float64)
    return order_corners(_refined(box, points), direction)


def _refined(
    box: npt.NDArray[np.float64], contour: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Sub-pixel corners: a line fitted to each side's contour points, moved out half a pixel.

    Each contour point belongs to the nearest side of the rectangle ``box`` (4, 2); the points of
    the middle :data:`SIDE_FRACTION` of a side within 1.5 px of their median offset from it (a
    shaft stub on the side does not count) give its total-least-squares line, which is then
    moved half a pixel outward (the contour runs through the centres of the boundary pixels);
    adjacent lines meet at the corners. A side with too few points keeps the rectangle's side.
    """
    centre = box.mean(axis=0)
    lines = []
    for k in range(4):
        a, b = box[k], box[(k + 1) % 4]
        t = b - a
        length = float(np.linalg.norm(t))
        t = t / length
        n = np.array([-t[1], t[0]])
        if (a - centre) @ n < 0.0:
            n = -n
        r = contour - a
        along, off = r @ t, r @ n
        near = (np.abs(off) < 0.15 * length) & (np.abs(along / length - 0.5) < SIDE_FRACTION / 2)
        # A stub of the shaft on the handle's front side pushes the rectangle out: the side is
        # where most of its points lie (their median offset), not the rectangle's edge.
        middle = float(np.median(off[near])) if near.any() else 0.0
        keep = near & (np.abs(off - middle) < 1.5)
        point, normal = a, n
        if keep.sum() >= 5:
            pts = contour[keep]
            mean = pts.mean(axis=0)
            normal = np.linalg.svd(pts - mean)[2][-1]
            normal = normal if normal @ n > 0.0 else -normal
            point = mean
        lines.append((point + 0.5 * normal, normal))
    corners = []
    for k in range(4):
        (p1, n1), (p2, n2) = lines[k - 1], lines[k]
        A = np.vstack([n1, n2])
        corners.append(np.linalg.solve(A, [n1 @ p1, n2 @ p2]))
    return np.asarray(corners, dtype=float)


def _without_shaft(m: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The mask opened by the disk of the module docstring (the shaft removed)."""
    inscribed = float(cv2.distanceTransform(m, cv2.DIST_L2, 3).max())
    radius = max(1, int(OPENING_FRACTION * inscribed))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return np.asarray(cv2.morphologyEx(m, cv2.MORPH_OPEN, disk), dtype=np.uint8)


__all__ = ["MIN_AREA_PX", "OPENING_FRACTION", "corner_order", "handle_corners", "order_corners"]
