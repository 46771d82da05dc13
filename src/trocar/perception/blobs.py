"""Blobs of the instruments' colours: code bands and handles, found coarse and cut out fine.

The code bands are the largest blob of each code colour, found on the image down-scaled by
:data:`COARSE` and cut out at full resolution. The handles are what a morphological opening of
the blue-or-code mask keeps (a disc a few shaft widths across removes the shafts), on the
down-scaled image, grown back by a coarse pixel and cut by the full-resolution mask; a blob that
holds several code bands (touching handles) is split between them by nearest band (the bands'
Voronoi cells). Every blob comes with its bounding box, so that later steps look only there.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.colour import BLUE, CODES, HueClass, to_hsv

BoolImage = npt.NDArray[np.bool_]
#: Bounding box (x, y, width, height) [px].
Box = tuple[int, int, int, int]
#: Smallest code band and handle areas that count [px].
MIN_CODE_AREA = 40
MIN_HANDLE_AREA = 150
#: Down-scaling of the image for finding blobs and the handles' morphology (the shaft lines and
#: the band centres use full resolution).
COARSE = 4


#: Saturation floor of the coarse search for the instruments' region: a down-scaled pixel that
#: mixes an instrument's edge with the table is paler than the instrument.
ROI_MIN_SATURATION = 40
#: Margin of the region around what the coarse search finds [px] (a multiple of COARSE).
ROI_MARGIN = 8 * COARSE
#: The colour class of the coarse search: the instruments' blue only. Every code band lies inside
#: its handle's blue outline, and a code hue with that low a saturation floor would take the
#: beige table for yellow (the region would be the whole table).
_LOOSE = HueClass(BLUE.hue, BLUE.width, ROI_MIN_SATURATION, BLUE.min_value)


def region_of_interest(image: npt.NDArray[np.uint8]) -> Box | None:
    """The box (x, y, w, h) [px] that holds every instrument's pixels, or None if none is seen.

    The image is sampled every :data:`COARSE` pixels (a shaft is wider than that) and the pixels
    of the instruments' blue with a low saturation floor (:data:`ROI_MIN_SATURATION`) are kept;
    their bounding box,
    grown by :data:`ROI_MARGIN` and aligned to the coarse grid (so that the blob steps see the
    same coarse pixels as on the whole image), clipped to the image.
    """
    h, w = image.shape[:2]
    small = to_hsv(coarse_samples(image[: h // COARSE * COARSE, : w // COARSE * COARSE]))
    found = _LOOSE.mask(small)
    if not found.any():
        return None
    x, y, bw, bh = bounds(found)
    x0, y0 = max(0, x * COARSE - ROI_MARGIN), max(0, y * COARSE - ROI_MARGIN)
    x1 = min(w, (x + bw) * COARSE + ROI_MARGIN)
    y1 = min(h, (y + bh) * COARSE + ROI_MARGIN)
    return x0, y0, x1 - x0, y1 - y0


def coarse_samples(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """Every :data:`COARSE`-th pixel of every :data:`COARSE`-th row: ``image[::COARSE, ::COARSE]``.

    For sizes that are multiples of :data:`COARSE`, OpenCV's nearest-neighbour resize by the
    exact factor picks the same pixels (source ``COARSE * i``) without numpy's strided copy.
    """
    h, w = image.shape[:2]
    if h % COARSE or w % COARSE:
        return np.ascontiguousarray(image[::COARSE, ::COARSE])
    size = (w // COARSE, h // COARSE)
    return np.asarray(cv2.resize(image, size, interpolation=cv2.INTER_NEAREST), dtype=np.uint8)


def coarse_area(mask: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """A 0/1 mask (H, W) down-scaled by :data:`COARSE` with ``cv2.INTER_AREA``.

    Each coarse pixel is the mean of its ``COARSE x COARSE`` block rounded half to even: for a
    0/1 mask, 1 where more than half the block is set. That count is taken with strided sums
    when the size is a multiple of :data:`COARSE` (the same result as OpenCV's, faster).
    """
    h, w = mask.shape
    if h % COARSE or w % COARSE:
        size = (w // COARSE, h // COARSE)
        return np.asarray(cv2.resize(mask, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    rows = mask[0::COARSE].copy()
    for k in range(1, COARSE):
        rows += mask[k::COARSE]
    count = rows[:, 0::COARSE].copy()
    for k in range(1, COARSE):
        count += rows[:, k::COARSE]
    return np.asarray(count > COARSE * COARSE // 2).view(np.uint8)


def bounds(mask: BoolImage) -> tuple[int, int, int, int]:
    """Bounding box (x, y, w, h) of a mask's pixels (the mask must hold some)."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask[rows[0] : rows[-1] + 1].any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)


def centroid(mask: BoolImage, box: Box | None = None) -> FloatArray:
    """Centre of mass (x, y) [px] of a mask's pixels (only its ``box`` is read when given)."""
    x, y, w, h = bounds(mask) if box is None else box
    m = cv2.moments(mask[y : y + h, x : x + w].astype(np.uint8), binaryImage=True)
    return np.array([x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]])


def grown_box(box: Box, grow: int, shape: tuple[int, ...]) -> tuple[slice, slice]:
    """The slices of a box grown by ``grow`` px on each side, clipped to the image."""
    x, y, w, h = box
    return (
        slice(max(0, y - grow), min(shape[0], y + h + grow)),
        slice(max(0, x - grow), min(shape[1], x + w + grow)),
    )


def pixels_of(mask: npt.NDArray[np.uint8] | BoolImage) -> npt.NDArray[np.int64]:
    """The (x, y) of a mask's nonzero pixels (n, 2)."""
    # A contiguous bool mask is read as its bytes (0 or 1) without a copy.
    plain = mask.dtype == np.bool_ and mask.flags.c_contiguous
    found = cv2.findNonZero(mask.view(np.uint8) if plain else mask.astype(np.uint8))
    return np.zeros((0, 2), np.int64) if found is None else found.reshape(-1, 2).astype(np.int64)


def code_bands(hsv: npt.NDArray[np.uint8]) -> dict[str, tuple[BoolImage, Box]]:
    """The largest blob of each code colour (at least :data:`MIN_CODE_AREA` px) and its box.

    Blobs are found on the image down-scaled by :data:`COARSE` and cut out at full resolution.
    """
    h, w = hsv.shape[:2]
    coarse = coarse_samples(hsv)
    # One labelling of all the code colours' coarse pixels; each blob's pixels counted per colour
    # (the bands of two instruments never touch: each sits inside its handle's blue frame).
    classes = np.zeros(coarse.shape[:2], dtype=np.uint8)
    for k, cls in enumerate(CODES.values(), start=1):
        classes[cls.mask(coarse)] = k
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        (classes > 0).view(np.uint8), connectivity=8
    )
    counts = np.bincount(
        (labels * (len(CODES) + 1) + classes).ravel(), minlength=n * (len(CODES) + 1)
    ).reshape(n, len(CODES) + 1)
    bands = {}
    for c, (name, cls) in enumerate(CODES.items(), start=1):
        if n <= 1 or counts[1:, c].max() == 0:
            continue
        k = 1 + int(np.argmax(counts[1:, c]))
        x, y, bw, bh = (int(v) * COARSE for v in stats[k, :4])
        x0, y0 = max(0, x - COARSE), max(0, y - COARSE)
        roi = cls.mask(hsv[y0 : y + bh + COARSE, x0 : x + bw + COARSE]).astype(np.uint8)
        m, labels, roi_stats, _ = cv2.connectedComponentsWithStats(roi, connectivity=8)
        if m <= 1:
            continue
        j = 1 + int(np.argmax(roi_stats[1:, cv2.CC_STAT_AREA]))
        if roi_stats[j, cv2.CC_STAT_AREA] < MIN_CODE_AREA:
            continue
        band = np.zeros((h, w), dtype=bool)
        band[y0 : y0 + roi.shape[0], x0 : x0 + roi.shape[1]] = labels == j
        bx, by, bw_, bh_ = (int(v) for v in roi_stats[j, :4])
        bands[name] = (band, (x0 + bx, y0 + by, bw_, bh_))
    return bands


def disc(diameter: float) -> npt.NDArray[np.uint8]:
    """An elliptic structuring element of an odd diameter of at least 3 px."""
    d = max(3, round(diameter) | 1)
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d)))


def handle_blobs(
    body: BoolImage, bands: dict[str, tuple[BoolImage, Box]], shaft_width: float
) -> list[tuple[str | None, BoolImage, Box]]:
    """The handle blobs (full resolution), their boxes and the code band each holds.

    Args:
        body: The instruments' pixels: the blue ones and the code bands' (each band inside its
            handle's blue frame, so that a handle is one blob).
        bands: The code bands (:func:`code_bands`).
        shaft_width: The shafts' width [px] (the opening removes what is not wider than 3 of it).
    """
    h, w = body.shape
    filled = body.astype(np.uint8)
    small = coarse_area(filled)
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, disc(3.0 * shaft_width / COARSE))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    names = sorted(bands)
    handles: list[tuple[str | None, BoolImage, Box]] = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] * COARSE**2 < MIN_HANDLE_AREA:
            continue
        # The coarse blob, grown by a coarse pixel and cut back by the full-resolution mask
        # (without the pixels of other blobs), keeps the handle's edges at full resolution.
        x0, y0, bw, bh = (int(v) * COARSE for v in stats[k, :4])
        x, y = max(0, x0 - COARSE), max(0, y0 - COARSE)
        bw, bh = min(x0 + bw + COARSE, w) - x, min(y0 + bh + COARSE, h) - y
        blob = np.zeros(body.shape, dtype=bool)
        box = np.s_[y : y + bh, x : x + bw]
        # The coarse labels under the box's full-resolution pixels (pixel (i, j) lies in the
        # coarse pixel (i // COARSE, j // COARSE)).
        labels_box = _upsampled(np.asarray(labels, np.int32), (x, y, bw, bh))
        near = cv2.dilate((labels_box == k).astype(np.uint8), disc(2 * COARSE + 1)) > 0
        blob[box] = near & (filled[box] > 0) & ((labels_box == 0) | (labels_box == k))
        inside = [
            name
            for name in names
            if _overlap(bands[name][1], (x, y, bw, bh)) and (blob[box] & bands[name][0][box]).any()
        ]
        if not inside:
            handles.append((None, blob, (x, y, bw, bh)))
        elif len(inside) == 1:
            handles.append((inside[0], blob, (x, y, bw, bh)))
        else:
            cells = split_blob(blob, {name: bands[name][0] for name in inside}, (x, y, bw, bh))
            handles += [(name, cell, (x, y, bw, bh)) for name, cell in cells]
    return handles


def _overlap(a: Box, b: Box) -> bool:
    """Whether two boxes (x, y, w, h) share a pixel."""
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def _upsampled(labels: npt.NDArray[np.int32], box: Box) -> npt.NDArray[np.int32]:
    """The coarse labels under the full-resolution pixels of ``box`` (nearest coarse pixel).

    Full-resolution pixel (i, j) lies in coarse pixel (i // COARSE, j // COARSE), clipped to the
    coarse image (rows, then columns, taken one axis at a time).
    """
    x, y, bw, bh = box
    rows = np.minimum(np.arange(y, y + bh) // COARSE, labels.shape[0] - 1)
    cols = np.minimum(np.arange(x, x + bw) // COARSE, labels.shape[1] - 1)
    r0, c0 = int(rows[0]), int(cols[0])
    sub = labels[r0 : int(rows[-1]) + 1, c0 : int(cols[-1]) + 1]
    return np.asarray(sub.take(rows - r0, axis=0).take(cols - c0, axis=1))


def split_blob(
    blob: BoolImage, bands: dict[str, BoolImage], box: Box | None = None
) -> list[tuple[str | None, BoolImage]]:
    """Split a blob of touching handles between its code bands: the bands' Voronoi cells.

    Args:
        blob: The blob's pixels (H, W).
        bands: The masks (H, W) of the code bands it holds.
        box: A box (x, y, w, h) that holds the blob and the bands: the cells are computed there
            only (the same cells; the rest of the image is not looked at).
    """
    x, y, w, h = (0, 0, blob.shape[1], blob.shape[0]) if box is None else box
    cut = np.s_[y : y + h, x : x + w]
    markers = np.ones((h, w), dtype=np.uint8)
    for band in bands.values():
        markers[band[cut]] = 0
    _, nearest = cv2.distanceTransformWithLabels(
        markers, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_CCOMP
    )
    out: list[tuple[str | None, BoolImage]] = []
    for name, band in bands.items():
        cell = np.zeros(blob.shape, dtype=bool)
        cell[cut] = blob[cut] & (nearest == int(np.median(nearest[band[cut]])))
        out.append((name, cell))
    return out


__all__ = [
    "COARSE",
    "MIN_CODE_AREA",
    "MIN_HANDLE_AREA",
    "Box",
    "bounds",
    "centroid",
    "coarse_area",
    "coarse_samples",
    "code_bands",
    "disc",
    "grown_box",
    "handle_blobs",
    "pixels_of",
    "region_of_interest",
    "split_blob",
]
