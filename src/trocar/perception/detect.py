"""Detection and identification of the instruments in one colour image.

Each instrument is a blue body (a box handle and a thin shaft) whose handle carries a coloured
code band (:mod:`trocar.perception.colour`). In one image:

1. the code bands are the largest blob of each code colour; each names an instrument;
2. the handles are what a morphological opening of the blue-or-code mask keeps (a disc a few
   shaft widths across, scaled from the size of the code bands, removes the shafts); touching
   handles are split between their code bands by nearest band (the Voronoi cells of the bands);
   a handle blob without a code band is an unidentified instrument;
3. each shaft is the line through the blue pixels left outside the handles that starts at its
   handle: RANSAC (one sample near the handle, one anywhere) keeps the pixels within half a shaft
   width plus a pixel of the line, and a least-squares fit (cv2.fitLine) of those gives the
   centre line. Pixels of a neighbour's shaft that touches it, or of a finger, do not fit;
4. the instrument's mask is its handle and its shaft's pixels; its centre of mass and contour
   come from that mask, its direction in the image from the handle toward the tip.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.colour import BLUE, CODES, to_hsv

BoolImage = npt.NDArray[np.bool_]
#: Smallest code band and handle areas that count [px].
MIN_CODE_AREA = 40
MIN_HANDLE_AREA = 150
#: Code band width over shaft diameter in the model (0.08 m / 0.01 m).
CODE_OVER_SHAFT = 8.0
#: RANSAC draws of the shaft line.
RANSAC_DRAWS = 128
#: Down-scaling of the image for finding blobs and the handles' morphology (the shaft lines and
#: the band centres use full resolution).
COARSE = 4


@dataclass(frozen=True, eq=False)
class Detection2D:
    """One instrument found in one image.

    Attributes:
        name: The instrument its code band names, or None (no code band seen).
        mask: Its pixels (H, W): handle (code band included) and shaft.
        handle_mask: The handle's pixels (H, W) (code band included).
        contour: Its outer contour (N, 2) [px] (x, y).
        centroid_px: Centre of mass of the mask (2,) [px].
        angle_rad: Direction of the shaft from the handle toward the tip in pixel coordinates
            (x right, y down), ``atan2(dy, dx)`` [rad].
        code_px: Centre of mass of the code band (2,) [px] (NaN when unidentified).
        code_area_px: The code band's area [px] (0 when unidentified).
        handle_px: Centre of mass of the handle blob (2,) [px].
        shaft_point: A point of the shaft's centre line (2,) [px] (its pixels' mean).
        shaft_dir: Unit direction of the centre line toward the tip (2,).
        shaft_pixels: The shaft's pixels (M, 2) [px] that fit the line.
        shaft_width_px: The shaft's width estimated from the code band's size [px].
    """

    name: str | None
    mask: BoolImage
    handle_mask: BoolImage
    contour: npt.NDArray[np.int64]
    centroid_px: FloatArray
    angle_rad: float
    code_px: FloatArray
    code_area_px: float
    handle_px: FloatArray
    shaft_point: FloatArray
    shaft_dir: FloatArray
    shaft_pixels: npt.NDArray[np.int64]
    shaft_width_px: float


def _centroid(mask: BoolImage) -> FloatArray:
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    m = cv2.moments(mask[y : y + h, x : x + w].astype(np.uint8), binaryImage=True)
    return np.array([x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]])


def fit_line(points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Total least-squares line of points (n, 2): (mean point, unit direction)."""
    P = np.asarray(points, dtype=float)
    mean = P.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((P - mean).T))
    return mean, np.asarray(vectors[:, -1])


def _pixels(mask: npt.NDArray[np.uint8] | BoolImage) -> npt.NDArray[np.int64]:
    """The (x, y) of a mask's nonzero pixels (n, 2)."""
    found = cv2.findNonZero(mask.astype(np.uint8))
    return np.zeros((0, 2), np.int64) if found is None else found.reshape(-1, 2).astype(np.int64)


def code_bands(hsv: npt.NDArray[np.uint8]) -> dict[str, BoolImage]:
    """The largest blob of each code colour (at least :data:`MIN_CODE_AREA` px), by name.

    Blobs are found on the image down-scaled by :data:`COARSE` and cut out at full resolution.
    """
    h, w = hsv.shape[:2]
    bands = {}
    for name, cls in CODES.items():
        full = cls.mask(hsv).astype(np.uint8)
        small = cv2.resize(full, (w // COARSE, h // COARSE), interpolation=cv2.INTER_NEAREST)
        n, _, stats, _ = cv2.connectedComponentsWithStats(small, connectivity=8)
        if n <= 1:
            continue
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        x, y, bw, bh = (int(v) * COARSE for v in stats[k, :4])
        x0, y0 = max(0, x - COARSE), max(0, y - COARSE)
        roi = full[y0 : y + bh + COARSE, x0 : x + bw + COARSE]
        m, labels, roi_stats, _ = cv2.connectedComponentsWithStats(roi, connectivity=8)
        if m <= 1:
            continue
        j = 1 + int(np.argmax(roi_stats[1:, cv2.CC_STAT_AREA]))
        if roi_stats[j, cv2.CC_STAT_AREA] < MIN_CODE_AREA:
            continue
        band = np.zeros((h, w), dtype=bool)
        band[y0 : y0 + roi.shape[0], x0 : x0 + roi.shape[1]] = labels == j
        bands[name] = band
    return bands


def _disc(diameter: float) -> npt.NDArray[np.uint8]:
    d = max(3, round(diameter) | 1)
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d)))


def _fit_shaft(
    pixels: npt.NDArray[np.int64],
    near: npt.NDArray[np.int64],
    tolerance: float,
    seed: int,
    anchor: FloatArray,
    reach: float,
) -> npt.NDArray[np.bool_]:
    """RANSAC inliers of the line through one pixel of ``near`` and one of ``pixels``.

    Only lines that pass within ``reach`` [px] of ``anchor`` (the handle's centre: the shaft's
    axis runs through the handle) count, so a neighbour's shaft near the handle is not taken.
    """
    rng = np.random.default_rng(seed)
    P = pixels.astype(float)
    if len(near) == 0 or len(P) < 2:
        return np.zeros(len(P), dtype=bool)
    score = P[rng.choice(len(P), size=min(len(P), 600), replace=False)]
    a = near[rng.integers(len(near), size=RANSAC_DRAWS)].astype(float)
    b = P[rng.integers(len(P), size=RANSAC_DRAWS)]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    usable = length >= 3.0 * tolerance
    if not usable.any():
        return np.zeros(len(P), dtype=bool)
    a, d, length = a[usable], d[usable], length[usable]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    through = np.abs(np.einsum("ij,ij->i", anchor - a, normal)) <= reach
    if not through.any():
        return np.zeros(len(P), dtype=bool)
    a, normal = a[through], normal[through]
    offsets = score @ normal.T - np.einsum("ij,ij->i", a, normal)
    k = int(np.argmax((np.abs(offsets) <= tolerance).sum(axis=0)))
    return np.asarray(np.abs((P - a[k]) @ normal[k]) <= tolerance)


def _widen(
    pixels: npt.NDArray[np.int64], inliers: npt.NDArray[np.bool_], shaft_width: float
) -> npt.NDArray[np.bool_]:
    """Grow RANSAC's core of the shaft to its full width: refit, keep pixels within a width."""
    for _ in range(2):
        if inliers.sum() < 2:
            return inliers
        point, direction = fit_line(pixels[inliers])
        normal = np.array([-direction[1], direction[0]])
        inliers = np.abs((pixels - point) @ normal) <= shaft_width + 1.0
    return inliers


def _handles(
    body: BoolImage, bands: dict[str, BoolImage], shaft_width: float
) -> list[tuple[str | None, BoolImage]]:
    """The handle blobs (full resolution) and the code band each holds (None: none)."""
    h, w = body.shape
    filled = body.astype(np.uint8)
    grow = int(np.ceil(1.25 * shaft_width)) + 1
    for band in bands.values():  # the thin blue frame around a band must not break the handle
        x, y, bw, bh = cv2.boundingRect(band.astype(np.uint8))
        box = np.s_[max(0, y - grow) : y + bh + grow, max(0, x - grow) : x + bw + grow]
        grown = cv2.dilate(band[box].astype(np.uint8), _disc(2.5 * shaft_width))
        filled[box] |= grown & (filled[box] | band[box].astype(np.uint8))
    small = cv2.resize(filled, (w // COARSE, h // COARSE), interpolation=cv2.INTER_AREA)
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, _disc(3.0 * shaft_width / COARSE))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    big = cv2.resize(labels.astype(np.uint16), (w, h), interpolation=cv2.INTER_NEAREST)
    names = sorted(bands)
    handles: list[tuple[str | None, BoolImage]] = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] * COARSE**2 < MIN_HANDLE_AREA:
            continue
        x, y, bw, bh = (int(v) * COARSE for v in stats[k, :4])
        blob = np.zeros(body.shape, dtype=bool)
        box = np.s_[y : y + bh, x : x + bw]
        blob[box] = (big[box] == k) & (filled[box] > 0)
        inside = [name for name in names if (blob & bands[name]).any()]
        if not inside:
            handles.append((None, blob))
        elif len(inside) == 1:
            handles.append((inside[0], blob))
        else:
            handles += _split(blob, {name: bands[name] for name in inside})
    return handles


def _split(blob: BoolImage, bands: dict[str, BoolImage]) -> list[tuple[str | None, BoolImage]]:
    """Split a blob of touching handles between its code bands: the bands' Voronoi cells."""
    markers = np.ones(blob.shape, dtype=np.uint8)
    for band in bands.values():
        markers[band] = 0
    _, nearest = cv2.distanceTransformWithLabels(
        markers, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_CCOMP
    )
    return [
        (name, blob & (nearest == int(np.median(nearest[band])))) for name, band in bands.items()
    ]


def detect_instruments(image: npt.NDArray[np.uint8], *, seed: int = 0) -> tuple[Detection2D, ...]:
    """Every instrument seen in an RGB image (H, W, 3) uint8, identified ones first by name.

    Args:
        image: The colour image.
        seed: Seed of the RANSAC draws (the same image and seed give the same result).

    Returns:
        One :class:`Detection2D` per instrument whose handle is seen.
    """
    hsv = to_hsv(image)
    blue = BLUE.mask(hsv)
    bands = code_bands(hsv)
    body = blue.copy()
    for band in bands.values():
        body |= band
    side = float(np.median([np.sqrt(b.sum()) for b in bands.values()])) if bands else 40.0
    shaft_width = max(2.0, side / CODE_OVER_SHAFT)
    handles = _handles(body, bands, shaft_width)
    taken = np.zeros(body.shape, dtype=np.uint8)
    for _, handle in handles:
        x, y, bw, bh = cv2.boundingRect(handle.astype(np.uint8))
        grow = int(np.ceil(1.5 * shaft_width))
        box = np.s_[max(0, y - grow) : y + bh + grow, max(0, x - grow) : x + bw + grow]
        taken[box] |= cv2.dilate(handle[box].astype(np.uint8), _disc(1.5 * shaft_width))
    shaft_px = _pixels(blue & (taken == 0))
    detections = []
    for i, (name, handle) in enumerate(handles):
        x, y, bw, bh = cv2.boundingRect(handle.astype(np.uint8))
        lo = np.array([x, y]) - 4.0 * shaft_width
        hi = np.array([x + bw, y + bh]) + 4.0 * shaft_width
        near = shaft_px[np.all((shaft_px >= lo) & (shaft_px <= hi), axis=1)]
        anchor = _centroid(bands[name]) if name is not None else _centroid(handle)
        reach = CODE_OVER_SHAFT * shaft_width / 2
        inliers = _fit_shaft(shaft_px, near, shaft_width / 2 + 1.0, seed + i, anchor, reach)
        inliers = _widen(shaft_px, inliers, shaft_width)
        found = _detection(name, handle, shaft_px[inliers], bands.get(name), shaft_width, blue)
        detections.append(found)
    detections.sort(key=lambda d: (d.name is None, d.name or "", *d.handle_px))
    return tuple(detections)


def _detection(
    name: str | None,
    handle: BoolImage,
    shaft: npt.NDArray[np.int64],
    band: BoolImage | None,
    shaft_width: float,
    blue: BoolImage,
) -> Detection2D:
    mask = handle.copy()
    handle_px = _centroid(handle)
    if len(shaft) >= 2:
        mask[shaft[:, 1], shaft[:, 0]] = True
        point, direction = fit_line(shaft)
        if (point - handle_px) @ direction < 0.0:
            direction = -direction
        # The blue between the handle and the shaft's first fitted pixels joins them.
        x, y, bw, bh = cv2.boundingRect(handle.astype(np.uint8))
        grow = int(np.ceil(2.0 * shaft_width))
        y0, x0 = max(0, y - grow), max(0, x - grow)
        box = np.s_[y0 : y + bh + grow, x0 : x + bw + grow]
        gy, gx = np.nonzero(blue[box])
        gap = np.column_stack([gx + x0, gy + y0])
        normal = np.array([-direction[1], direction[0]])
        near = np.abs((gap - point) @ normal) <= shaft_width / 2 + 1.0
        mask[gap[near, 1], gap[near, 0]] = True
    else:
        direction, point = np.array([np.nan, np.nan]), np.array([np.nan, np.nan])
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    contours, _ = cv2.findContours(
        mask[y : y + h, x : x + w].astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    contour = max(contours, key=len).reshape(-1, 2).astype(np.int64) + np.array([x, y])
    return Detection2D(
        name=name,
        mask=mask,
        handle_mask=handle,
        contour=contour,
        centroid_px=_centroid(mask),
        angle_rad=float(np.arctan2(direction[1], direction[0])),
        code_px=_centroid(band) if band is not None else np.array([np.nan, np.nan]),
        code_area_px=float(band.sum()) if band is not None else 0.0,
        handle_px=handle_px,
        shaft_point=point,
        shaft_dir=direction,
        shaft_pixels=shaft,
        shaft_width_px=shaft_width,
    )


__all__ = ["Detection2D", "code_bands", "detect_instruments"]
