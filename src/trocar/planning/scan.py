"""Scan poses: arm configurations from which the hand's stereo pair sees the table or the phantom.

The stereo cameras look along the palm's z axis from the palm face (``trocar.robots.bh282``), so a
scan pose is a flange pose: the cameras' midpoint C0 at a point of view, its z axis toward the
target, its x axis (the stereo baseline) along a chosen world direction. For the tool table the
baseline runs along world x, across the instruments, which lie along world y: their shafts then
cross the image rows (the epipolar lines of the rectified pair) steeply, which is where stereo
locates a line best. The configuration is the closed-form IK solution (:func:`trocar.kinematics.ik`)
that is elbow-up, inside the joint limits with a margin, and nearest the task's start pose over a
grid of arm angles.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray, frozen
from trocar.kinematics import elbow_up, fk, ik
from trocar.robots import bh282, iiwa14, scene

#: The cameras' midpoint in the flange frame E [m] (the palm face, 1 mm out).
P_E_C0 = frozen(bh282.X_EH[:3, 3] + np.array([0.0, 0.0, bh282.PALM_FACE_Z + 0.001]))
#: Joint-limit margin of a scan pose [rad].
LIMIT_MARGIN = float(np.deg2rad(5.0))
#: Centre of the instruments' region on the tool table and the table scan's viewpoint [m].
TABLE_TARGET = frozen([-0.30, -0.64, scene.TABLE_TOP_Z])
TABLE_VIEWPOINT = frozen([-0.30, -0.14, 1.68])
#: The phantom scan: the ports' mean and a viewpoint above and in front of them [m].
PHANTOM_TARGET = frozen(np.mean(scene.PORT_POSITIONS, axis=0))
PHANTOM_VIEWPOINT = frozen(np.mean(scene.PORT_POSITIONS, axis=0) + np.array([-0.22, 0.0, 0.30]))
#: The start pose scan poses stay near (the scenario default).
_START_Q = frozen([0.0, -0.35, 0.0, 1.2, 0.0, -1.0, 0.0])


@dataclass(frozen=True)
class ScanPose:
    """A scan configuration and the view it gives.

    Attributes:
        q: Joint positions (7,) [rad].
        X_WC0: Pose of the cameras' midpoint in W (4, 4) [m] (OpenCV axes, z the view direction).
    """

    q: FloatArray
    X_WC0: FloatArray


def camera_frame(
    viewpoint: npt.ArrayLike, target: npt.ArrayLike, baseline: npt.ArrayLike
) -> FloatArray:
    """Pose (4, 4) of a camera at ``viewpoint`` looking at ``target`` with x_C along ``baseline``.

    ``baseline`` is projected onto the image plane; it must not be parallel to the view.
    """
    p, t = np.asarray(viewpoint, dtype=float), np.asarray(target, dtype=float)
    z = (t - p) / np.linalg.norm(t - p)
    b = np.asarray(baseline, dtype=float)
    x = b - (b @ z) * z
    if np.linalg.norm(x) < 1e-6:
        raise TrocarError("the baseline direction must not be parallel to the view direction")
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = p
    return X


def scan_pose(
    viewpoint: npt.ArrayLike,
    target: npt.ArrayLike,
    baseline: npt.ArrayLike = (-1.0, 0.0, 0.0),
    *,
    like: npt.ArrayLike = _START_Q,
    psi_samples: int = 72,
) -> ScanPose:
    """The elbow-up configuration that puts the stereo midpoint at ``viewpoint`` facing ``target``.

    Args:
        viewpoint: Cameras' midpoint in W [m].
        target: Point the view centres on in W [m].
        baseline: World direction of the stereo baseline (x_C), projected onto the image plane.
        like: Configuration the solution should be nearest to [rad].
        psi_samples: Arm angles tried over [-pi, pi).

    Returns:
        The scan pose.

    Raises:
        TrocarError: No elbow-up solution inside the joint limits (less :data:`LIMIT_MARGIN`).
    """
    X_WC0 = camera_frame(viewpoint, target, baseline)
    X_EC0 = np.eye(4)
    X_EC0[:3, 3] = P_E_C0
    X_BE = np.linalg.inv(scene.X_WB) @ X_WC0 @ np.linalg.inv(X_EC0)
    psi = np.linspace(-np.pi, np.pi, psi_samples, endpoint=False)
    solution = ik(np.broadcast_to(X_BE, (psi_samples, 4, 4)), psi)
    q = solution.q.reshape(-1, 7)
    ok = np.all(np.isfinite(q), axis=1)
    ok &= np.all(q > iiwa14.Q_MIN + LIMIT_MARGIN, axis=1) & np.all(
        q < iiwa14.Q_MAX - LIMIT_MARGIN, axis=1
    )
    ok[ok] &= np.asarray(elbow_up(q[ok]))
    if not ok.any():
        raise TrocarError(
            f"no elbow-up scan pose inside the joint limits views {np.asarray(target).tolist()} "
            f"from {np.asarray(viewpoint).tolist()}"
        )
    candidates = q[ok]
    best = candidates[np.argmin(np.linalg.norm(candidates - np.asarray(like), axis=1))]
    check = scene.X_WB @ fk(best) @ X_EC0
    if not np.allclose(check, X_WC0, atol=1e-9):
        raise TrocarError("the scan pose's forward kinematics does not reach its view")
    return ScanPose(q=frozen(best), X_WC0=frozen(X_WC0))


@cache
def table_scan() -> ScanPose:
    """The scan pose above the tool table (all four instruments in both images)."""
    return scan_pose(TABLE_VIEWPOINT, TABLE_TARGET)


@cache
def phantom_scan() -> ScanPose:
    """The scan pose in front of the phantom (all four port openings in both images)."""
    return scan_pose(PHANTOM_VIEWPOINT, PHANTOM_TARGET, baseline=(0.0, 1.0, 0.0))


def table_scan_q() -> FloatArray:
    """The joint configuration (7,) [rad] of :func:`table_scan`."""
    return table_scan().q


def phantom_scan_q() -> FloatArray:
    """The joint configuration (7,) [rad] of :func:`phantom_scan`."""
    return phantom_scan().q


__all__ = [
    "ScanPose",
    "camera_frame",
    "phantom_scan",
    "phantom_scan_q",
    "scan_pose",
    "table_scan",
    "table_scan_q",
]
