"""Annotated images: the detections' contours, grasp points and the reprojected estimates."""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np
import numpy.typing as npt

from trocar.perception.camera import Calibration, project
from trocar.perception.detect import Detection2D
from trocar.perception.grasp_points import fast_grasp_points
from trocar.perception.pose import InstrumentEstimate
from trocar.robots import instrument

#: Overlay colours (RGB): contour, grasp points, reprojected estimate, text.
CONTOUR = (255, 255, 255)
GRASP = (255, 140, 0)
ESTIMATE = (0, 255, 0)
TEXT = (255, 255, 255)


def model_outline(X_WI: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """World points [m] of an instrument's drawn model: the handle's 8 corners, the axis ends.

    The axis runs from the body origin to the tip (2 points).
    """
    X = np.asarray(X_WI, dtype=float)
    h = np.asarray(instrument.HANDLE_SIZE) / 2
    corners = np.array(
        [[sx * h[0], sy * h[1], z] for sx in (-1, 1) for sy in (-1, 1) for z in (-2 * h[2], 0.0)]
    )
    axis = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, instrument.SHAFT_LENGTH]])
    return corners @ X[:3, :3].T + X[:3, 3], axis @ X[:3, :3].T + X[:3, 3]


_EDGES = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
]


def annotate(
    image: npt.NDArray[np.uint8],
    camera: Calibration,
    detections: Mapping[str, Detection2D | None],
    estimates: Mapping[str, InstrumentEstimate],
) -> npt.NDArray[np.uint8]:
    """A copy of an RGB image with the detections and estimates drawn on it.

    Each detection's contour and growing-circle grasp points, labelled by name, and each
    estimated pose's outline reprojected (the handle box and the shaft axis).
    """
    out = np.array(image, copy=True)
    for name, detection in detections.items():
        if detection is None:
            continue
        cv2.polylines(out, [detection.contour.reshape(-1, 1, 2).astype(np.int32)], True, CONTOUR, 1)
        grasp = fast_grasp_points(detection.mask, detection.centroid_px)
        for x, y in grasp.points:
            cv2.circle(out, (int(x), int(y)), 5, GRASP, 2)
        c = detection.centroid_px
        cv2.putText(
            out, name, (int(c[0]) - 40, int(c[1]) + 60), cv2.FONT_HERSHEY_SIMPLEX, 0.5, TEXT, 1
        )
    for estimate in estimates.values():
        if not estimate.success:
            continue
        corners, axis = model_outline(estimate.X_WI)
        uv = project(camera, corners)
        for i, j in _EDGES:
            if np.all(np.isfinite(uv[[i, j]])):
                p, q = uv[i].round().astype(int), uv[j].round().astype(int)
                cv2.line(out, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), ESTIMATE, 1)
        ends = project(camera, axis)
        if np.all(np.isfinite(ends)):
            p, q = ends[0].round().astype(int), ends[1].round().astype(int)
            cv2.line(out, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), ESTIMATE, 1)
    return out


def write_rgb(path: str, image: npt.NDArray[np.uint8]) -> None:
    """Write an RGB image as PNG.

    Raises:
        OSError: the file cannot be written.
    """
    if not cv2.imwrite(path, cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f"cannot write image {path}")


__all__ = ["annotate", "model_outline", "write_rgb"]
