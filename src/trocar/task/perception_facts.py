"""The ``perception`` block of the summary and the overlay images of the vision pick.

Errors are taken against the simulator's pose of the instrument body (``World.body_pose``, not
the tracker): position error ``|p_est - p_true|`` [m], shaft axis error
``acos(z_est . z_true)`` [rad], roll error about the shaft ``|atan2(R[1, 0], R[0, 0])|`` of
``R = R_true^T R_est`` [rad].
"""

from __future__ import annotations

from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.planning.grasp import GraspPlan
from trocar.sim.render import StereoPair
from trocar.task.servo import VisualServo
from trocar.task.vision import goal_corners


class Estimate(Protocol):
    """What an instrument estimate offers here (the library's, or the handle-corner fit)."""

    @property
    def X_WI(self) -> FloatArray:
        """Body pose (4, 4) [m]."""
        ...

    @property
    def residual_m(self) -> float:
        """Fit residual [m]."""
        ...


def pose_errors(X_est: FloatArray, X_true: FloatArray) -> dict[str, float]:
    """Position [m], shaft axis [rad] and roll [rad] errors of an estimate (module docstring)."""
    R = X_true[:3, :3].T @ X_est[:3, :3]
    cos_axis = float(np.clip(X_est[:3, 2] @ X_true[:3, 2], -1.0, 1.0))
    return {
        "position_m": float(np.linalg.norm(X_est[:3, 3] - X_true[:3, 3])),
        "axis_rad": float(np.arccos(cos_axis)),
        "roll_rad": float(abs(np.arctan2(R[1, 0], R[0, 0]))),
    }


def pose_facts(X: FloatArray) -> dict[str, Any]:
    """Position, quaternion (wxyz) and shaft axis of a pose, as lists."""
    return {
        "position_m": [float(v) for v in X[:3, 3]],
        "quaternion_wxyz": [float(v) for v in quaternion_from_matrix(X[:3, :3])],
        "axis": [float(v) for v in X[:3, 2]],
    }


def estimate_facts(estimate: Estimate, truth: FloatArray) -> dict[str, Any]:
    """One estimate against the truth: ``estimate``, ``truth`` and ``errors``."""
    est = {**pose_facts(estimate.X_WI), "residual_m": float(estimate.residual_m)}
    return {
        "estimate": est,
        "truth": pose_facts(truth),
        "errors": pose_errors(estimate.X_WI, truth),
    }


def servo_facts(servo: VisualServo) -> dict[str, Any]:
    """The servo's outcome, its time to converge and its error against time."""
    t0 = servo.frames[0].t if servo.frames else 0.0
    return {
        "state": servo.state,
        "converged": servo.state == "converged",
        "time_s": servo.time_s,
        "final_error_px": servo.final_error_px,
        "tolerance_px": servo.tolerance_px,
        "image_size_px": [servo.renderer.width, servo.renderer.height],
        "frames": len(servo.frames),
        "dropped_frames": servo.dropped,
        "rate_hz": 1.0 / (servo.period_ticks * 1e-3),
        "t_s": [f.t - t0 for f in servo.frames],
        "error_px": [None if not np.isfinite(f.error_px) else f.error_px for f in servo.frames],
    }


def grasp_offset(plan: GraspPlan, truth: GraspPlan) -> dict[str, float | None]:
    """Offset of the planned grasp palm pose from the one planned on the true pose.

    ``position_m`` is the distance of the palm origins at the grasp, ``yaw_rad`` the angle
    between their x axes modulo pi (both hand yaws grip the same way).
    """
    if not truth.success:
        return {"position_m": None, "yaw_rad": None}
    a, b = plan.X_WH[1], truth.X_WH[1]
    cos = float(np.clip(abs(a[:3, 0] @ b[:3, 0]), 0.0, 1.0))
    return {
        "position_m": float(np.linalg.norm(a[:3, 3] - b[:3, 3])),
        "yaw_rad": float(np.arccos(cos)),
    }


def _draw(
    image: npt.NDArray[np.uint8], points: FloatArray, colour: tuple[int, int, int], closed: bool
) -> None:
    finite = points[np.all(np.isfinite(points), axis=1)]
    if len(finite) < 2:
        return
    poly = np.round(finite).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [poly], closed, colour, 2, cv2.LINE_AA)


def overlay(
    pair: StereoPair,
    estimate: Any | None,
    truth: FloatArray,
    goal_uv: FloatArray | None = None,
    seen_uv: FloatArray | None = None,
) -> npt.NDArray[np.uint8]:
    """The left image with the detection and estimate drawn on it.

    The detected contour is yellow, the reprojected estimate (handle top face and shaft) green,
    the true handle top face white; for the servo the goal corners are magenta and the seen ones
    cyan.
    """
    image = np.ascontiguousarray(pair.left.copy())
    camera = pair.left_camera
    corner_order = [0, 1, 3, 2]
    _draw(image, goal_corners(camera, truth)[corner_order], (255, 255, 255), True)
    if estimate is not None:
        left = getattr(estimate, "left", None)
        contour = getattr(left, "contour", None)
        if contour is not None:
            _draw(image, np.asarray(contour, dtype=float), (255, 220, 0), True)
        X = getattr(estimate, "X_WI", None)
        if X is not None and np.all(np.isfinite(X)):
            _draw(image, goal_corners(camera, X)[corner_order], (0, 220, 0), True)
            axis = (X @ np.array([[0, 0, -0.15, 1.0], [0, 0, 0.415, 1.0]]).T).T[:, :3]
            _draw(image, camera.project(axis), (0, 220, 0), False)
    if goal_uv is not None:
        _draw(image, goal_uv[corner_order], (255, 0, 255), True)
    if seen_uv is not None:
        _draw(image, seen_uv[corner_order], (0, 255, 255), True)
    return image


__all__ = ["estimate_facts", "grasp_offset", "overlay", "pose_errors", "pose_facts", "servo_facts"]
