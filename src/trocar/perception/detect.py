"""Detection and identification of the instruments in one colour image.

Each instrument is a blue body (a box handle and a thin shaft) whose handle carries a coloured
code band (:mod:`trocar.perception.colour`). In one image:

1. the code bands and the handles are found by :mod:`trocar.perception.blobs` (each code band
   names an instrument; touching handles are split between their bands; a handle blob without a
   code band is an unidentified instrument);
2. each shaft is the line through the blue pixels left outside the handles that starts at its
   handle and passes within half a band width of its band: RANSAC (one sample near the handle,
   one anywhere) keeps the pixels within half a shaft width plus a pixel of the line, and two
   least-squares refits keep those within half a width plus 2 px. Pixels of a neighbour's shaft
   that runs close, or of a finger, do not fit. The shaft's sub-pixel centre points come from its
   anti-aliased edges (:mod:`trocar.perception.subpixel`);
3. the instrument's mask is its handle and its shaft's pixels; its centre of mass and contour
   come from that mask, its direction in the image from the handle toward the tip.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.blobs import (
    Box,
    centroid,
    code_bands,
    disc,
    grown_box,
    handle_blobs,
    pixels_of,
)
from trocar.perception.colour import BLUE, to_hsv
from trocar.perception.subpixel import chroma, edge_centre_points

BoolImage = npt.NDArray[np.bool_]
#: Code band width over shaft diameter in the model (0.08 m / 0.01 m).
CODE_OVER_SHAFT = 8.0
#: RANSAC draws of the shaft line.
RANSAC_DRAWS = 128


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
        centre_points_px: Sub-pixel points (n, 2) [px] of the shaft's centre line, from its
            anti-aliased edges (:mod:`trocar.perception.subpixel`).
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
    centre_points_px: FloatArray
    shaft_width_px: float


def fit_line(points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Total least-squares line of points (n, 2): (mean point, unit direction)."""
    P = np.asarray(points, dtype=float)
    mean = P.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((P - mean).T))
    return mean, np.asarray(vectors[:, -1])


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
    """Grow RANSAC's core of the shaft to its full width.

    Refit the line, keep the pixels within half a width and 2 px of it (a neighbour's shaft that
    runs close is left out), twice.
    """
    for _ in range(2):
        if inliers.sum() < 2:
            return inliers
        point, direction = fit_line(pixels[inliers])
        normal = np.array([-direction[1], direction[0]])
        inliers = np.abs((pixels - point) @ normal) <= shaft_width / 2 + 2.0
    return inliers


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
    chroma_image = chroma(image)
    bands = code_bands(hsv)
    body = blue.copy()
    for band_mask, (x, y, bw, bh) in bands.values():
        body[y : y + bh, x : x + bw] |= band_mask[y : y + bh, x : x + bw]
    areas = [float(b[y : y + bh, x : x + bw].sum()) for b, (x, y, bw, bh) in bands.values()]
    side = float(np.median(np.sqrt(areas))) if bands else 40.0
    shaft_width = max(2.0, side / CODE_OVER_SHAFT)
    handles = handle_blobs(body, bands, shaft_width)
    taken = np.zeros(body.shape, dtype=np.uint8)
    for _, handle, hbox in handles:
        box = grown_box(hbox, int(np.ceil(1.5 * shaft_width)), body.shape)
        grown = np.asarray(
            cv2.dilate(handle[box].astype(np.uint8), disc(1.5 * shaft_width)), np.uint8
        )
        taken[box] |= grown
    shaft_px = pixels_of(blue & (taken == 0))
    detections = []
    for i, (name, handle, hbox) in enumerate(handles):
        x, y, bw, bh = hbox
        lo = np.array([x, y]) - 4.0 * shaft_width
        hi = np.array([x + bw, y + bh]) + 4.0 * shaft_width
        near = shaft_px[np.all((shaft_px >= lo) & (shaft_px <= hi), axis=1)]
        band = bands.get(name) if name is not None else None
        anchor = centroid(*band) if band is not None else centroid(handle, hbox)
        reach = CODE_OVER_SHAFT * shaft_width / 2
        inliers = _fit_shaft(shaft_px, near, shaft_width / 2 + 1.0, seed + i, anchor, reach)
        inliers = _widen(shaft_px, inliers, shaft_width)
        found = _detection(
            name, (handle, hbox), shaft_px[inliers], band, shaft_width, blue, chroma_image
        )
        detections.append(found)
    detections.sort(key=lambda d: (d.name is None, d.name or "", *d.handle_px))
    return tuple(detections)


def _detection(
    name: str | None,
    handle_blob: tuple[BoolImage, Box],
    shaft: npt.NDArray[np.int64],
    band: tuple[BoolImage, Box] | None,
    shaft_width: float,
    blue: BoolImage,
    chroma_image: npt.NDArray[np.int16],
) -> Detection2D:
    handle, hbox = handle_blob
    mask = handle.copy()
    handle_px = centroid(handle, hbox)
    if len(shaft) >= 2:
        mask[shaft[:, 1], shaft[:, 0]] = True
        point, direction = fit_line(shaft)
        if (point - handle_px) @ direction < 0.0:
            direction = -direction
        # The blue between the handle and the shaft's first fitted pixels joins them.
        box = grown_box(hbox, int(np.ceil(2.0 * shaft_width)), mask.shape)
        y0, x0 = box[0].start, box[1].start
        gy, gx = np.nonzero(blue[box])
        gap = np.column_stack([gx + x0, gy + y0])
        normal = np.array([-direction[1], direction[0]])
        near = np.abs((gap - point) @ normal) <= shaft_width / 2 + 1.0
        mask[gap[near, 1], gap[near, 0]] = True
    else:
        direction, point = np.array([np.nan, np.nan]), np.array([np.nan, np.nan])
    x, y, w, h = hbox
    if len(shaft):
        x1 = max(x + w, int(shaft[:, 0].max()) + 1)
        y1 = max(y + h, int(shaft[:, 1].max()) + 1)
        x, y = min(x, int(shaft[:, 0].min())), min(y, int(shaft[:, 1].min()))
        w, h = x1 - x, y1 - y
    contours, _ = cv2.findContours(
        mask[y : y + h, x : x + w].astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    contour = max(contours, key=len).reshape(-1, 2).astype(np.int64) + np.array([x, y])
    return Detection2D(
        name=name,
        mask=mask,
        handle_mask=handle,
        contour=contour,
        centroid_px=centroid(mask, (x, y, w, h)),
        angle_rad=float(np.arctan2(direction[1], direction[0])),
        code_px=centroid(*band) if band is not None else np.array([np.nan, np.nan]),
        code_area_px=float(band[0][grown_box(band[1], 0, band[0].shape)].sum()) if band else 0.0,
        handle_px=handle_px,
        shaft_point=point,
        shaft_dir=direction,
        shaft_pixels=shaft,
        centre_points_px=edge_centre_points(chroma_image, shaft, direction)
        if len(shaft) >= 2
        else np.zeros((0, 2)),
        shaft_width_px=shaft_width,
    )


__all__ = ["Detection2D", "code_bands", "detect_instruments"]
