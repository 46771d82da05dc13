"""The trocar ports from a stereo view of the green phantom: each opening's 3-D centre and axis.

In each image the openings are the holes of the outer surface's green (:data:`colour.GREEN`, and
at least :data:`DARK_RATIO` of the local brightest green, since the inner walls seen through an
opening are green too but darker): contours of the second level of OpenCV's two-level
hierarchy, at least :data:`MIN_HOLE_AREA` px and :data:`MIN_RELATIVE_AREA` of the largest
opening, whose area fills at least :data:`MIN_FILL` of their fitted ellipse (the slivers where
the phantom's wall pieces meet fail these). Holes are matched between the images along the
epipolar lines (the right hole nearest the left centre's epipolar line, with a similar area).

An opening's rim on the outer surface is a circle (a 12-gon of 8.4 mm inradius); its image is an
ellipse. The centre is the triangulation of the two ellipse centres. The axis comes from the
ellipse's shape: a circle whose normal makes an angle tau with the line of sight appears with
minor/major axis ratio cos(tau), tilted about the major axis, which gives two candidate normals
per image, ``n = rotate(-d, +-tau about m)`` (d the unit ray to the centre, m the major axis
direction back-projected perpendicular to d). The left and right candidates that agree best are
averaged. The axis points out of the body, toward the cameras. Ports are named F1..F4 in the
order of decreasing world y (the scene's order); with more or fewer than 4 openings they are
``port_1`` ...
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import axis_angle
from trocar.perception.camera import (
    Calibration,
    centre,
    epipolar_lines,
    fundamental,
    rays,
    triangulate,
)
from trocar.perception.colour import GREEN, to_hsv

#: Smallest opening [px], the least fraction of its ellipse it must fill, and the least fraction
#: of the largest opening's area (the slivers between wall pieces are a tenth of an opening).
MIN_HOLE_AREA = 30
MIN_FILL = 0.85
MIN_RELATIVE_AREA = 0.25
#: The outer surface is the green at least DARK_RATIO as bright as the brightest green within
#: LOCAL_PX [px]: through an opening the camera sees the phantom's inner walls, green too but
#: lit from another side (about 0.6 of the surface's brightness; nearer when a bright light
#: clips the surface at 255: at 1.4x a ratio of 0.8 lost an opening, 0.85 and 0.9 keep all four).
DARK_RATIO = 0.85
LOCAL_PX = 41
#: Largest distance from the epipolar line of a matched opening [px].
MAX_EPIPOLAR_PX = 4.0


@dataclass(frozen=True)
class Opening2D:
    """One opening in one image.

    Attributes:
        centre_px: Ellipse centre (2,) [px].
        axes_px: Ellipse axes (major, minor) [px].
        angle_rad: Direction of the major axis in the image [rad].
        area_px: Area of the opening [px].
    """

    centre_px: FloatArray
    axes_px: tuple[float, float]
    angle_rad: float
    area_px: float


@dataclass(frozen=True)
class PortEstimate:
    """The stereo estimate of one port opening.

    Attributes:
        name: ``"F1"`` .. ``"F4"`` (see the module docstring).
        centre_m: Centre of the opening on the outer surface (3,) [m].
        axis: Unit normal of the opening, out of the body (3,).
        residual_px: Distance of the right ellipse centre from the left one's epipolar line [px].
        axis_spread_rad: Angle between the left and right images' axis estimates [rad].
    """

    name: str
    centre_m: FloatArray
    axis: FloatArray
    residual_px: float
    axis_spread_rad: float


def detect_openings(image: npt.NDArray[np.uint8]) -> list[Opening2D]:
    """The openings (holes of the green phantom) in an RGB image, largest first."""
    hsv = to_hsv(image)
    green = GREEN.mask(hsv).astype(np.uint8)
    value = hsv[..., 2] * green
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (LOCAL_PX, LOCAL_PX))
    local = cv2.dilate(value, kernel)
    surface = green & (value >= DARK_RATIO * local)
    closed = cv2.morphologyEx(surface.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    contours, hierarchy = cv2.findContours(
        np.asarray(closed, dtype=np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE
    )
    out = []
    if hierarchy is None:
        return out
    for contour, (_, _, _, parent) in zip(contours, hierarchy[0], strict=True):
        if parent < 0 or len(contour) < 6:
            continue
        area = float(cv2.contourArea(contour))
        if area < MIN_HOLE_AREA:
            continue
        (cx, cy), (w, h), angle = cv2.fitEllipse(contour)
        if area < MIN_FILL * np.pi * w * h / 4.0:
            continue
        major, minor = max(w, h), min(w, h)
        theta = np.deg2rad(angle) + (np.pi / 2 if h > w else 0.0)
        out.append(Opening2D(np.array([cx, cy]), (major, minor), float(theta), area))
    out.sort(key=lambda o: -o.area_px)
    return [o for o in out if o.area_px >= MIN_RELATIVE_AREA * out[0].area_px]


def _normals(camera: Calibration, opening: Opening2D) -> list[FloatArray]:
    """The two candidate outward normals of a circle imaged as ``opening``."""
    d = rays(camera, opening.centre_px[None])[0]
    step = 0.5 * opening.axes_px[0]
    ends = opening.centre_px + step * np.array(
        [np.cos(opening.angle_rad), np.sin(opening.angle_rad)]
    )
    m = rays(camera, ends[None])[0] - d
    m -= (m @ d) * d
    m /= np.linalg.norm(m)
    tau = float(np.arccos(np.clip(opening.axes_px[1] / opening.axes_px[0], 0.0, 1.0)))
    return [axis_angle(m, sign * tau) @ -d for sign in (1.0, -1.0)]


def estimate_ports(
    left_image: npt.NDArray[np.uint8],
    right_image: npt.NDArray[np.uint8],
    left_camera: Calibration,
    right_camera: Calibration,
) -> tuple[PortEstimate, ...]:
    """Detect the port openings in a stereo pair and estimate their centres and axes.

    Returns:
        One estimate per opening seen in both images, named as in the module docstring.
    """
    left = detect_openings(left_image)
    right = detect_openings(right_image)
    F = fundamental(left_camera, right_camera)
    found = []
    used: set[int] = set()
    for opening in left:
        line = epipolar_lines(F, opening.centre_px[None])[0]
        best, best_d = -1, MAX_EPIPOLAR_PX
        for j, other in enumerate(right):
            if j in used or not 0.5 < other.area_px / opening.area_px < 2.0:
                continue
            dist = abs(float(line @ np.append(other.centre_px, 1.0)))
            if dist < best_d:
                best, best_d = j, dist
        if best < 0:
            continue
        used.add(best)
        other = right[best]
        point = triangulate(
            (left_camera, right_camera), (opening.centre_px[None], other.centre_px[None])
        )[0]
        pairs = [
            (float(np.arccos(np.clip(a @ b, -1.0, 1.0))), a, b)
            for a in _normals(left_camera, opening)
            for b in _normals(right_camera, other)
        ]
        spread, a, b = min(pairs, key=lambda t: t[0])
        axis = (a + b) / np.linalg.norm(a + b)
        if axis @ (centre(left_camera) - point) < 0.0:
            axis = -axis
        found.append((point, axis, best_d, spread))
    found.sort(key=lambda f: -f[0][1])
    names = (
        [f"F{k}" for k in range(1, 5)]
        if len(found) == 4
        else [f"port_{k}" for k in range(1, len(found) + 1)]
    )
    return tuple(
        PortEstimate(name, p, n, float(r), float(s))
        for name, (p, n, r, s) in zip(names, found, strict=True)
    )


__all__ = ["Opening2D", "PortEstimate", "detect_openings", "estimate_ports"]
