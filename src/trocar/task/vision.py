"""What the vision pick sees: the handle's corners as servo features, their goal, stereo depth.

- :func:`top_face_corners` are the handle's top-face corners in the instrument frame I (the face
  that is up on the table, ``+y_I``); :func:`goal_corners` projects them, from an estimated
  ``X_WI``, into the left camera placed where the pre-grasp view puts it, in the order of
  :func:`~trocar.perception.handle_corners.order_corners`.
- :class:`DetectorFeatures` is the servo's feature source: every frame it detects the named
  instrument in both images (:func:`trocar.perception.detect_instruments`), takes its handle's
  corners (:func:`~trocar.perception.handle_corners.handle_corners` of :func:`full_handle`) in
  each and triangulates the pairs (:func:`triangulate`) for their depth in the left camera. It
  returns None when the instrument is not found in either image.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk
from trocar.perception.detect import Detection2D, detect_instruments
from trocar.perception.handle_corners import corner_order, handle_corners, order_corners
from trocar.robots import instrument
from trocar.sim.render import CameraModel, StereoPair
from trocar.task.servo import Features


def top_face_corners() -> FloatArray:
    """The handle's top-face corners (4, 3) [m] in I (``y_I`` up when the instrument rests)."""
    hx, hy, hz = (float(v) for v in instrument.HANDLE_SIZE)
    return np.array([[sx * hx / 2, hy / 2, z] for sx in (-1.0, 1.0) for z in (-hz, 0.0)])


def shaft_direction_px(camera: CameraModel, X_WI: FloatArray) -> FloatArray:
    """Image direction (2,) of the shaft toward the tip at the handle, in ``camera``."""
    ends = (X_WI @ np.array([[0.0, 0.0, -0.075, 1.0], [0.0, 0.0, 0.075, 1.0]]).T).T[:, :3]
    uv = camera.project(ends)
    return np.asarray(uv[1] - uv[0], dtype=float)


def goal_camera(
    camera: CameraModel, q_now: FloatArray, q_goal: FloatArray, X_WB: FloatArray
) -> CameraModel:
    """``camera`` (seen at configuration ``q_now``) moved rigidly with the flange to ``q_goal``."""
    X_EC = np.linalg.inv(X_WB @ fk(q_now)) @ camera.X_WC
    return replace(camera, X_WC=X_WB @ fk(q_goal) @ X_EC)


def levelled(X_WI: FloatArray) -> FloatArray:
    """``X_WI`` turned about its shaft so that ``y_I`` is as near world up as it can be.

    An instrument resting on the table has its handle's top face up; the stereo roll is the
    noisiest part of the estimate, and the servo's goal must be a view a camera can reach.
    """
    z = X_WI[:3, 2]
    up = np.array([0.0, 0.0, 1.0])
    y = up - (up @ z) * z
    y /= np.linalg.norm(y)
    out = np.array(X_WI, dtype=float)
    out[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    return out


def model_corners(camera: CameraModel, X_WI: FloatArray) -> FloatArray:
    """The top-face corners (4, 3) in I, in the image order they take in ``camera`` at ``X_WI``."""
    c = top_face_corners()
    uv = camera.project((X_WI[:3, :3] @ c.T).T + X_WI[:3, 3])
    return c[corner_order(uv, shaft_direction_px(camera, X_WI))]


def goal_corners(camera: CameraModel, X_WI: FloatArray) -> FloatArray:
    """Where the handle's top-face corners of an instrument at ``X_WI`` appear in ``camera``."""
    P = (X_WI[:3, :3] @ top_face_corners().T).T + X_WI[:3, 3]
    return order_corners(camera.project(P), shaft_direction_px(camera, X_WI))


@dataclass(frozen=True)
class CornerPose:
    """The instrument pose fitted to the triangulated handle corners.

    Attributes:
        X_WI: Body pose (4, 4) [m].
        residual_m: RMS distance of the corners from the fitted model's [m].
        roll_rad: Roll of ``y_I`` from world up about the shaft [rad].
    """

    X_WI: FloatArray
    residual_m: float
    roll_rad: float


def corner_pose(points_W: FloatArray, corners_I: FloatArray) -> CornerPose:
    """The rigid pose that best maps the model corners (4, 3) in I onto the points (4, 3) in W.

    Kabsch: with centred sets ``A`` (model) and ``B`` (seen), ``H = A^T B = U S V^T`` gives
    ``R = V diag(1, 1, det(V U^T)) U^T`` and ``p = mean(B) - R mean(A)``.
    """
    a0, b0 = corners_I.mean(axis=0), points_W.mean(axis=0)
    U, _, Vt = np.linalg.svd((corners_I - a0).T @ (points_W - b0))
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(Vt.T @ U.T)))])
    R = Vt.T @ D @ U.T
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, b0 - R @ a0
    fitted = (R @ corners_I.T).T + X[:3, 3]
    residual = float(np.sqrt(np.mean(np.sum((fitted - points_W) ** 2, axis=1))))
    roll = float(np.arctan2(R[:, 1] @ levelled(X)[:3, 0], R[:, 1] @ levelled(X)[:3, 1]))
    return CornerPose(X_WI=X, residual_m=residual, roll_rad=roll)


def shaft_of(corners: FloatArray) -> FloatArray:
    """The shaft's image direction (2,) of four ordered corners: front pair minus back pair."""
    return np.asarray(corners[2:].mean(axis=0) - corners[:2].mean(axis=0), dtype=float)


def triangulate(
    left: CameraModel, right: CameraModel, uv_left: npt.ArrayLike, uv_right: npt.ArrayLike
) -> FloatArray:
    """World points (N, 3) [m] seen at pixels ``uv_left`` and ``uv_right`` (N, 2): linear DLT.

    Each point solves ``min |A X|`` over homogeneous ``X`` with the rows
    ``u P_3 - P_1``, ``v P_3 - P_2`` of both projection matrices ``P = K [R_CW | p_CW]``.
    """
    PL, PR = left.projection_matrix(), right.projection_matrix()
    a, b = np.atleast_2d(uv_left), np.atleast_2d(uv_right)
    out = np.empty((len(a), 3))
    for i, ((ul, vl), (ur, vr)) in enumerate(zip(a, b, strict=True)):
        A = np.vstack(
            [ul * PL[2] - PL[0], vl * PL[2] - PL[1], ur * PR[2] - PR[0], vr * PR[2] - PR[1]]
        )
        X = np.linalg.svd(A)[2][-1]
        out[i] = X[:3] / X[3]
    return out


def depths(camera: CameraModel, points_W: FloatArray) -> FloatArray:
    """Depths (N,) [m] of world points along ``camera``'s optical axis."""
    return np.asarray((points_W - camera.X_WC[:3, 3]) @ camera.X_WC[:3, 2], dtype=float)


#: Blue over red [0-255] of the instrument body's pixels: its blue stays far above its red from
#: the darkest to the most washed-out shading (the table and the code bands are below zero).
BLUISH = 40
#: Downscaling of the opening that removes the shaft, and the margin it is grown back by [px].
COARSE = 4
HANDLE_MARGIN_PX = 8
#: Fewest body pixels outside the handle that locate the shaft [px].
MIN_SHAFT_PX = 200


def full_handle(
    image: npt.NDArray[np.uint8], detection: Detection2D
) -> tuple[npt.NDArray[np.bool_], FloatArray | None]:
    """The handle's pixels (H, W) at full resolution.

    The body is what is bluish (blue at least :data:`BLUISH` above red; bright light washes the
    top face out of a hue class, not out of this); its connected part under the detection's handle
    blob, opened on a :data:`COARSE` grid by a disk of 0.4 times its largest inscribed radius (the
    shaft does not survive), grown back by :data:`HANDLE_MARGIN_PX` and cut back to the body
    gives the handle. What is left of a shaft stub, the side fit of
    :func:`~trocar.perception.handle_corners.handle_corners` ignores.

    Returns:
        The handle's pixels, and the centre [px] of the body's pixels outside it (the shaft's
        visible part; None when fewer than :data:`MIN_SHAFT_PX`).
    """
    rgb = image.astype(np.int16)
    body = ((rgb[..., 2] - rgb[..., 0]) > BLUISH).astype(np.uint8)
    n, labels = cv2.connectedComponents(body, connectivity=8)
    seed = detection.mask.copy()
    seed[detection.shaft_pixels[:, 1], detection.shaft_pixels[:, 0]] = False
    under = labels[seed & (body > 0)]
    if n < 2 or under.size == 0:
        return np.zeros(body.shape, dtype=np.bool_), None
    part = (labels == np.bincount(under).argmax()).astype(np.uint8)
    # The code band is a hole in the body's colour: fill it, or the handle is a thin frame.
    outline, _ = cv2.findContours(part, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    solid = np.zeros_like(part)
    cv2.drawContours(solid, outline, -1, 1, thickness=cv2.FILLED)
    part = solid
    h, w = part.shape
    small = cv2.resize(part, (w // COARSE, h // COARSE), interpolation=cv2.INTER_AREA)
    radius = max(1, int(0.4 * float(cv2.distanceTransform(small, cv2.DIST_L2, 3).max())))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    opened = cv2.resize(
        cv2.morphologyEx(small, cv2.MORPH_OPEN, disk), (w, h), interpolation=cv2.INTER_NEAREST
    )
    size = 2 * HANDLE_MARGIN_PX + 1
    grown = cv2.dilate(opened, np.ones((size, size), np.uint8))
    rest = np.nonzero((part > 0) & (grown == 0))
    shaft = None if rest[0].size < MIN_SHAFT_PX else np.array([rest[1].mean(), rest[0].mean()])
    return np.asarray((grown > 0) & (part > 0)), shaft


#: Closest a corner may be to the image border [px].
BORDER_PX = 3.0


def _inside(corners: FloatArray, width: int, height: int) -> bool:
    """Whether every corner is at least :data:`BORDER_PX` inside the image."""
    lo, hi = BORDER_PX - 0.5, np.array([width, height]) - 0.5 - BORDER_PX
    return bool(np.all((corners >= lo) & (corners <= hi)))


@dataclass
class DetectorFeatures:
    """The named instrument's handle corners in a stereo pair, from the detector (RGB only).

    Args:
        name: The instrument to follow.
        direction: The shaft's image direction (2,) [px] toward the tip expected in the first
            frame (e.g. that of the goal view); then the last frame's.
        detections: Frames in which it was found in both images (a count, for the summary).
        misses: Frames in which it was not.
    """

    name: str
    direction: FloatArray
    detections: int = 0
    misses: int = 0
    last_left: FloatArray | None = field(default=None, repr=False)
    last_points: FloatArray | None = field(default=None, repr=False)
    last_shaft: FloatArray | None = field(default=None, repr=False)

    def shaft_reversed(self) -> bool:
        """Whether the shaft seen in the last frame leaves the handle at its back corners.

        True means the order of the corners (from the goal view, from the scan's estimate) has
        front and back the wrong way round: the shaft is seen on the other side.
        """
        if self.last_left is None or self.last_shaft is None:
            return False
        centre = self.last_left.mean(axis=0)
        return bool((self.last_shaft - centre) @ shaft_of(self.last_left) < 0.0)

    def __call__(self, pair: StereoPair) -> Features | None:
        """The corners in the left image and their stereo depths, or None if not seen."""
        corners: list[FloatArray] = []
        for image in (pair.left, pair.right):
            found = [d for d in detect_instruments(image) if d.name == self.name]
            if not found:
                self.misses += 1
                return None
            # The corners are ordered by where the shaft pointed in the last frame (the two
            # cameras are parallel; the servo turns the view little from frame to frame).
            handle, shaft = full_handle(image, found[0])
            c = handle_corners(handle, self.direction, with_shaft=False)
            if c is not None and not _inside(c, image.shape[1], image.shape[0]):
                c = None  # a handle cut by the image border has false corners
            if not corners:
                self.last_shaft = shaft
            if c is None:
                self.misses += 1
                return None
            corners.append(c)
        P = triangulate(pair.left_camera, pair.right_camera, corners[0], corners[1])
        self.detections += 1
        self.direction = shaft_of(corners[0])
        self.last_left = corners[0]
        self.last_points = P
        return Features(uv=corners[0], Z=depths(pair.left_camera, P))


__all__ = [
    "CornerPose",
    "DetectorFeatures",
    "corner_pose",
    "depths",
    "goal_camera",
    "goal_corners",
    "levelled",
    "model_corners",
    "shaft_direction_px",
    "shaft_of",
    "top_face_corners",
    "triangulate",
]
