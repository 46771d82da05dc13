"""The handle's long edges in an image: sub-pixel points of the box edges parallel to the shaft.

The handle is a box around the shaft's axis; its four long edges run parallel to the axis at
``(x, y) = (+-hx, +-hy)`` in the instrument frame I, from ``z = -2 hz`` to the shaft's root at
``z = 0`` (``hx, hy, hz``: half of :data:`trocar.robots.instrument.HANDLE_SIZE`). The two top
edges (``y = +hy``, the face that is up when the instrument rests) are read: where the side face
below is hidden, against the table (an outline); where it shows, between the lit top face and the
darker side face (a crease). Both are steps between two flat colours, long (the handle's length)
and close to the body origin, so that they fix the pose's depth there, where the shaft's line is
only extrapolated (:mod:`trocar.perception.pose_fit`). The bottom edges are not read: resting on
the table, the box sinks into it by the contact's penetration (0.2 mm here) and the image shows
where the side face meets the table instead (a bias of about 0.1 px, 0.1 mm in depth, measured
on the benchmark's placements; a real table would add a contact shadow).

An edge predicted from a first pose estimate is read row by row (for an edge steeper than 45 deg;
column by column otherwise) in a window of ``2 HALF_WINDOW + 1`` pixels centred on the predicted
crossing. With ``c_a`` and ``c_b`` the mean colours of the window's two outer pixels on each side,
each pixel's share ``alpha`` of side b is the projection of its colour on the segment from
``c_a`` to ``c_b`` (all three channels, as in :mod:`trocar.perception.subpixel`); side a then
covers ``sum(1 - alpha)`` pixels of the window, and the edge lies that far from the window's
start (the coverage integral: exact for the renderer's area-weighted anti-aliasing whatever the
edge's sub-pixel slope over the row). A row is read only where both sides are flat (their two
outer pixels agree within :data:`~trocar.perception.subpixel.FLAT_LEVELS` in every channel), the
two colours differ by at least :data:`MIN_CONTRAST` levels, and the edge lies within
:data:`MAX_SHIFT_PX` of its prediction; :data:`END_TRIM` of the edge's length at each end (the
corners, where the short edges meet it) is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.camera import Calibration, project
from trocar.perception.edge_kernels import step_windows
from trocar.perception.subpixel import FLAT_LEVELS
from trocar.robots import instrument

#: Half sizes of the handle box [m] (x_I, y_I, z_I).
HX, HY, HZ = (float(v) / 2 for v in instrument.HANDLE_SIZE)
#: Pixels on each side of the predicted crossing that a row reads.
HALF_WINDOW = 3
#: Fraction of an edge's image length left out at each end.
END_TRIM = 0.12
#: Least colour difference [levels] (Euclidean, RGB) between an edge's two sides.
MIN_CONTRAST = 20.0
#: Largest distance [px] between a read edge point and its prediction.
MAX_SHIFT_PX = 1.5
#: Least image width [px] of a face beside an edge that is read (the window's side and a pixel
#: of the prediction's error).
MIN_FACE_PX = HALF_WINDOW + 2.0


@dataclass(frozen=True)
class EdgeObservation:
    """One long edge of the handle read in one image.

    Attributes:
        offset_I: The edge's (x, y) in I [m] (it runs along z_I from -2 hz to 0).
        points: Its sub-pixel points (n, 2) [px].
    """

    offset_I: tuple[float, float]
    points: FloatArray


#: The long edges' (x, y) in I, and for each the other edge of its side face and of the top face.
_EDGES = np.array([[sx * HX, sy * HY] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])
_SIDE_MATE = np.array([1, 0, 3, 2])
_TOP_MATE = np.array([2, 3, 0, 1])


#: The long edges' ends and middles in I (4 x 3, 3) (z = -2 hz, 0, -hz for each edge).
_ENDS_I = np.array([[x, y, z] for x, y in _EDGES for z in (-2.0 * HZ, 0.0, -HZ)])


def _edge_images(X_WI: FloatArray, camera: Calibration) -> FloatArray:
    """The long edges' ends and middles in the image (4, 3, 2) [px] (z = -2 hz, 0, -hz)."""
    uv = project(camera, _ENDS_I @ X_WI[:3, :3].T + X_WI[:3, 3])
    return np.asarray(uv.reshape(4, 3, 2))


def _readable(X_WI: FloatArray, camera: Calibration, uv: FloatArray) -> list[int]:
    """The indices into :data:`_EDGES` of the top edges that can be read (module docstring).

    An edge counts when one of its faces faces the camera (the camera's centre, in I, lies
    beyond the face's plane), and every such face is at least :data:`MIN_FACE_PX` wide in the
    image across the edge (a face seen at a grazing angle would put its far edge, or the
    background, inside the window).
    """
    c = (np.asarray(camera.X_WC[:3, 3], dtype=float) - X_WI[:3, 3]) @ X_WI[:3, :3]
    sees_top = bool(c[1] > HY)
    out = []
    for k in (1, 3):  # the top edges, (-hx, hy) and (hx, hy); the bottom ones are on the table
        d = uv[k, 1] - uv[k, 0]
        normal = np.array([-d[1], d[0]]) / float(np.hypot(d[0], d[1]))
        sees_side = bool(np.sign(_EDGES[k, 0]) * c[0] > HX)
        for seen, mate in ((sees_side, _SIDE_MATE[k]), (sees_top, _TOP_MATE[k])):
            if seen and abs(float((uv[mate, 2] - uv[k, 0]) @ normal)) < MIN_FACE_PX:
                break
        else:
            if sees_side or sees_top:
                out.append(k)
    return out


def visible_long_edges(X_WI: FloatArray, camera: Calibration) -> list[tuple[float, float]]:
    """The (x, y) in I of the long edges that can be read (:func:`_readable`)."""
    uv = _edge_images(X_WI, camera)
    if not np.all(np.isfinite(uv)):
        return []
    return [(float(_EDGES[k, 0]), float(_EDGES[k, 1])) for k in _readable(X_WI, camera, uv)]


def edge_points(image: npt.NDArray[np.uint8], p0: FloatArray, p1: FloatArray) -> FloatArray:
    """Sub-pixel points (n, 2) [px] of the step edge predicted from ``p0`` to ``p1`` [px].

    See the module docstring; rows (or columns) that fail a check give no point.
    """
    return edges_points(image, [(p0, p1)])[0]


def _rows_of(
    p0: FloatArray, p1: FloatArray, height: int, width: int
) -> tuple[bool, npt.NDArray[np.int64], FloatArray, npt.NDArray[np.int64]] | None:
    """(steep, rows, predicted crossings, window starts) of an edge, in its (along, across)."""
    a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    d = b - a
    steep = abs(d[1]) >= abs(d[0])
    if not steep:
        a, b, d = a[::-1], b[::-1], d[::-1]
        height, width = width, height
    if d[1] < 0.0:
        a, b, d = b, a, -d
    if d[1] < 1.0:
        return None
    trim = END_TRIM * float(np.hypot(*d))
    rows = np.arange(int(np.ceil(a[1] + trim)), int(np.floor(b[1] - trim)) + 1)
    predicted = a[0] + (rows - a[1]) * (d[0] / d[1])
    start = np.rint(predicted).astype(np.int64) - HALF_WINDOW
    inside = (rows >= 0) & (rows < height) & (start >= 0) & (start + 2 * HALF_WINDOW < width)
    if not inside.any():
        return None
    return bool(steep), rows[inside], predicted[inside], start[inside]


def edges_points(
    image: npt.NDArray[np.uint8], segments: list[tuple[FloatArray, FloatArray]]
) -> list[FloatArray]:
    """:func:`edge_points` of several predicted edges (p0, p1)."""
    height, width = image.shape[:2]
    out = []
    for p0, p1 in segments:
        setup = _rows_of(p0, p1, height, width)
        if setup is None:
            out.append(np.zeros((0, 2)))
            continue
        steep, rows, predicted, start = setup
        edge, flat = step_windows(
            image, steep, rows, start, HALF_WINDOW, FLAT_LEVELS, MIN_CONTRAST**2
        )
        keep = flat & np.isfinite(edge) & (np.abs(edge - predicted) <= MAX_SHIFT_PX)
        points = np.column_stack([edge, rows])[keep].astype(float)
        out.append(np.asarray(points if steep else points[:, ::-1]))
    return out


def handle_edges(
    image: npt.NDArray[np.uint8], camera: Calibration, X_WI: FloatArray
) -> list[EdgeObservation]:
    """The readable long edges of the handle of an instrument near ``X_WI``, read in ``image``."""
    uv = _edge_images(X_WI, camera)
    if not np.all(np.isfinite(uv)):
        return []
    readable = _readable(X_WI, camera, uv)
    points = edges_points(image, [(uv[k, 0], uv[k, 1]) for k in readable])
    return [
        EdgeObservation((float(_EDGES[k, 0]), float(_EDGES[k, 1])), found)
        for k, found in zip(readable, points, strict=True)
    ]


__all__ = [
    "END_TRIM",
    "HALF_WINDOW",
    "MAX_SHIFT_PX",
    "MIN_CONTRAST",
    "MIN_FACE_PX",
    "EdgeObservation",
    "edge_points",
    "edges_points",
    "handle_edges",
    "visible_long_edges",
]
