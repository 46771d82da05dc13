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

import statistics
from dataclasses import dataclass, replace
from functools import cached_property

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
    region_of_interest,
)
from trocar.perception.colour import BLUE, check_rgb, to_hsv
from trocar.perception.shaft_line import fit_shaft, strip_pixels, widen
from trocar.perception.stereo import fit_line
from trocar.perception.subpixel import edge_centre_points

BoolImage = npt.NDArray[np.bool_]
#: Code band width over shaft diameter in the model (0.08 m / 0.01 m).
CODE_OVER_SHAFT = 8.0


@dataclass(frozen=True, eq=False)
class Detection2D:
    """One instrument found in one image.

    Attributes:
        name: The instrument its code band names, or None (no code band seen).
        box: The box (x, y, w, h) [px] in the image that holds all its pixels.
        box_mask: Its pixels inside ``box`` (h, w): handle (code band included) and shaft
            (:attr:`mask` is the same in the whole image).
        box_handle_mask: The handle's pixels inside ``box`` (h, w) (code band included).
        image_shape: The image's (H, W).
        inner_box: The box (x, y, w, h) [px] of the handle and the shaft's fitted pixels, where
            :attr:`contour` and :attr:`centroid_px` (computed when first read) are taken.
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
    box: Box
    box_mask: BoolImage
    box_handle_mask: BoolImage
    image_shape: tuple[int, int]
    inner_box: Box
    angle_rad: float
    code_px: FloatArray
    code_area_px: float
    handle_px: FloatArray
    shaft_point: FloatArray
    shaft_dir: FloatArray
    shaft_pixels: npt.NDArray[np.int64]
    centre_points_px: FloatArray
    shaft_width_px: float

    @cached_property
    def _inner(self) -> npt.NDArray[np.uint8]:
        x, y, w, h = self.inner_box
        bx, by = self.box[0], self.box[1]
        return np.ascontiguousarray(self.box_mask[y - by : y - by + h, x - bx : x - bx + w]).view(
            np.uint8
        )

    @cached_property
    def contour(self) -> npt.NDArray[np.int64]:
        """Its outer contour (N, 2) [px] (x, y) (of the mask inside :attr:`inner_box`)."""
        contours, _ = cv2.findContours(self._inner, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        x, y = self.inner_box[0], self.inner_box[1]
        outer = np.asarray(max(contours, key=len), dtype=np.int64).reshape(-1, 2)
        return np.asarray(outer + np.array([x, y], dtype=np.int64))

    @cached_property
    def centroid_px(self) -> FloatArray:
        """Centre of mass (2,) [px] of the mask inside :attr:`inner_box`."""
        m = cv2.moments(self._inner, binaryImage=True)
        x, y = self.inner_box[0], self.inner_box[1]
        return np.array([x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]])

    def _whole(self, part: BoolImage) -> BoolImage:
        x, y, w, h = self.box
        whole = np.zeros(self.image_shape, dtype=bool)
        whole[y : y + h, x : x + w] = part
        return whole

    @cached_property
    def mask(self) -> BoolImage:
        """Its pixels in the whole image (H, W): handle (code band included) and shaft."""
        return self._whole(self.box_mask)

    @cached_property
    def handle_mask(self) -> BoolImage:
        """The handle's pixels in the whole image (H, W) (code band included)."""
        return self._whole(self.box_handle_mask)


def detect_instruments(image: npt.NDArray[np.uint8], *, seed: int = 0) -> tuple[Detection2D, ...]:
    """Every instrument seen in an RGB image (H, W, 3) uint8, identified ones first by name.

    Args:
        image: The colour image.
        seed: Seed of the RANSAC draws (the same image and seed give the same result).

    Returns:
        One :class:`Detection2D` per instrument whose handle is seen.

    The work runs inside the region that holds the instruments
    (:func:`trocar.perception.blobs.region_of_interest`, found on the down-scaled image); the
    results are in the whole image's pixels.
    """
    check_rgb(image)
    roi = region_of_interest(image)
    if roi is None:
        return ()
    x0, y0, w, h = roi
    crop = np.ascontiguousarray(image[y0 : y0 + h, x0 : x0 + w])
    shape = (image.shape[0], image.shape[1])
    found = [_shifted(d, x0, y0, shape) for d in _detect(crop, seed)]
    found.sort(key=lambda d: (d.name is None, d.name or "", *d.handle_px))
    return tuple(found)


def _shifted(d: Detection2D, x0: int, y0: int, shape: tuple[int, int]) -> Detection2D:
    """A detection in a crop at (x0, y0), in the pixels of the whole image of ``shape``."""
    offset = np.array([x0, y0])
    x, y, w, h = d.box
    return replace(
        d,
        box=(x + x0, y + y0, w, h),
        image_shape=shape,
        inner_box=(d.inner_box[0] + x0, d.inner_box[1] + y0, d.inner_box[2], d.inner_box[3]),
        code_px=d.code_px + offset,
        handle_px=d.handle_px + offset,
        shaft_point=d.shaft_point + offset,
        shaft_pixels=d.shaft_pixels + offset,
        centre_points_px=d.centre_points_px + offset,
    )


def _detect(image: npt.NDArray[np.uint8], seed: int) -> list[Detection2D]:
    """The detections of :func:`detect_instruments` in (a crop of) an image, in its pixels."""
    hsv = to_hsv(image)
    blue = BLUE.mask(hsv)
    bands = code_bands(hsv)
    body = blue.copy()
    for band_mask, (x, y, bw, bh) in bands.values():
        body[y : y + bh, x : x + bw] |= band_mask[y : y + bh, x : x + bw]
    areas = [float(b[y : y + bh, x : x + bw].sum()) for b, (x, y, bw, bh) in bands.values()]
    side = statistics.median(np.sqrt(areas).tolist()) if bands else 40.0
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
    shaft_xy = shaft_px.astype(float)
    sy = shaft_px[:, 1]
    detections = []
    for i, (name, handle, hbox) in enumerate(handles):
        x, y, bw, bh = hbox
        lo = np.array([x, y]) - 4.0 * shaft_width
        hi = np.array([x + bw, y + bh]) + 4.0 * shaft_width
        # The pixels come row by row (cv2.findNonZero): the rows in range are one slice.
        first = int(np.searchsorted(sy, lo[1], side="left"))
        last = int(np.searchsorted(sy, hi[1], side="right"))
        in_rows = shaft_px[first:last]
        near = in_rows[(in_rows[:, 0] >= lo[0]) & (in_rows[:, 0] <= hi[0])]
        band = bands.get(name) if name is not None else None
        anchor = centroid(*band) if band is not None else centroid(handle, hbox)
        reach = CODE_OVER_SHAFT * shaft_width / 2
        inliers = fit_shaft(shaft_xy, near, shaft_width / 2 + 1.0, seed + i, anchor, reach)
        inliers = widen(shaft_xy, inliers, shaft_width)
        found = _detection(
            name, (handle, hbox), shaft_px[inliers], (band, anchor), shaft_width, blue, image
        )
        detections.append(found)
    return detections


def _detection(
    name: str | None,
    handle_blob: tuple[BoolImage, Box],
    shaft: npt.NDArray[np.int64],
    band_and_centre: tuple[tuple[BoolImage, Box] | None, FloatArray],
    shaft_width: float,
    blue: BoolImage,
    image: npt.NDArray[np.uint8],
) -> Detection2D:
    handle, hbox = handle_blob
    band, band_px = band_and_centre
    handle_px = centroid(handle, hbox)
    gap = np.zeros((0, 2), dtype=np.int64)
    if len(shaft) >= 2:
        point, direction = fit_line(shaft)
        if (point - handle_px) @ direction < 0.0:
            direction = -direction
        # The blue between the handle and the shaft's first fitted pixels joins them.
        grown = grown_box(hbox, int(np.ceil(2.0 * shaft_width)), blue.shape)
        gap = strip_pixels(blue, grown, point, direction, shaft_width / 2 + 1.0)
    else:
        direction, point = np.array([np.nan, np.nan]), np.array([np.nan, np.nan])
    # The box of the handle and the shaft (the contour and the centre of mass are taken there)
    # and the box of all the mask's pixels (the gap's too).
    x, y, w, h = hbox
    if len(shaft):
        x1 = max(x + w, int(shaft[:, 0].max()) + 1)
        y1 = max(y + h, int(shaft[:, 1].max()) + 1)
        x, y = min(x, int(shaft[:, 0].min())), min(y, int(shaft[:, 1].min()))
        w, h = x1 - x, y1 - y
    ax, ay, ax1, ay1 = x, y, x + w, y + h
    if len(gap):
        ax, ay = min(ax, int(gap[:, 0].min())), min(ay, int(gap[:, 1].min()))
        ax1, ay1 = max(ax1, int(gap[:, 0].max()) + 1), max(ay1, int(gap[:, 1].max()) + 1)
    all_box = (ax, ay, ax1 - ax, ay1 - ay)
    cut = np.s_[all_box[1] : all_box[1] + all_box[3], all_box[0] : all_box[0] + all_box[2]]
    box_handle = handle[cut].copy()
    mask = box_handle.copy()
    for pixels in (shaft, gap):
        if len(pixels):
            flat = (pixels[:, 1] - all_box[1]) * all_box[2] + (pixels[:, 0] - all_box[0])
            mask.reshape(-1)[flat] = True
    return Detection2D(
        name=name,
        box=all_box,
        box_mask=mask,
        box_handle_mask=box_handle,
        image_shape=(blue.shape[0], blue.shape[1]),
        inner_box=(x, y, w, h),
        angle_rad=float(np.arctan2(direction[1], direction[0])),
        code_px=band_px if band is not None else np.array([np.nan, np.nan]),
        code_area_px=float(band[0][grown_box(band[1], 0, band[0].shape)].sum()) if band else 0.0,
        handle_px=handle_px,
        shaft_point=point,
        shaft_dir=direction,
        shaft_pixels=shaft,
        centre_points_px=edge_centre_points(image, shaft, direction)
        if len(shaft) >= 2
        else np.zeros((0, 2)),
        shaft_width_px=shaft_width,
    )


__all__ = ["Detection2D", "code_bands", "detect_instruments"]
