"""The servo's image features: handle corners in masks, their order, stereo and the corner pose."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from trocar.geometry.so3 import axis_angle
from trocar.perception.handle_corners import handle_corners, order_corners
from trocar.sim.render import CameraModel, intrinsics
from trocar.task.phases.register_port import port_frame
from trocar.task.vision import corner_pose, levelled, top_face_corners, triangulate


def _rectangle_mask(
    centre: np.ndarray, half: tuple[float, float], angle: float, shaft: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A mask of a rotated rectangle (drawn 8x supersampled, then thresholded at half cover)."""
    s = 8
    big = np.zeros((480 * s, 640 * s), np.uint8)
    d = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-d[1], d[0]])
    corners = np.array(
        [centre + a * half[0] * d + b * half[1] * n for a in (-1, 1) for b in (-1, 1)]
    )
    poly = corners[[0, 1, 3, 2]]
    # Pixel (i, j) covers [j - 0.5, j + 0.5]: supersample point (J, I) is at ((J + 0.5) / s - 0.5).
    cv2.fillPoly(big, [np.round((poly + 0.5) * s - 0.5).astype(np.int32)], 1)
    if shaft:
        tip = centre + (half[0] + 150.0) * d
        start = centre + half[0] * d
        p0 = np.round((start + 0.5) * s - 0.5).astype(int)
        p1 = np.round((tip + 0.5) * s - 0.5).astype(int)
        cv2.line(big, tuple(int(v) for v in p0), tuple(int(v) for v in p1), 1, 8 * s)
    mask = cv2.resize(big.astype(np.float32), (640, 480), interpolation=cv2.INTER_AREA) >= 0.5
    return mask, corners, d


@pytest.mark.parametrize("angle", [0.0, 0.3, -1.1, 2.5])
@pytest.mark.parametrize("shaft", [False, True])
def test_handle_corners_are_found_to_a_pixel_in_the_instrument_order(
    angle: float, shaft: bool
) -> None:
    mask, corners, d = _rectangle_mask(np.array([320.3, 240.7]), (90.0, 55.0), angle, shaft)
    found = handle_corners(mask, d, with_shaft=shaft)
    assert found is not None
    expected = order_corners(corners, d)
    np.testing.assert_allclose(found, expected, atol=0.6)
    # back corners first (against the shaft direction), then front
    assert (found[2:] - found[:2]).mean(axis=0) @ d > 0.0


def test_a_mask_too_small_or_a_missing_direction_gives_none() -> None:
    assert handle_corners(np.zeros((50, 50), bool), np.array([1.0, 0.0])) is None
    mask, _, _ = _rectangle_mask(np.array([320.0, 240.0]), (60.0, 30.0), 0.0, False)
    assert handle_corners(mask, np.array([np.nan, 0.0]), with_shaft=False) is None


def _camera(p: np.ndarray) -> CameraModel:
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = p
    return CameraModel("test", 1280, 720, 50.0, intrinsics(1280, 720, 50.0), X)


def test_triangulation_recovers_known_points() -> None:
    left, right = _camera(np.array([-0.02, 0.0, 0.3])), _camera(np.array([0.02, 0.0, 0.3]))
    P = np.random.default_rng(3).uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.05], (10, 3))
    np.testing.assert_allclose(
        triangulate(left, right, left.project(P), right.project(P)), P, atol=1e-9
    )


def test_the_corner_pose_recovers_a_pose_and_its_residual() -> None:
    X = np.eye(4)
    X[:3, :3] = axis_angle(np.array([0.0, 0.0, 1.0]), 0.4) @ axis_angle(
        np.array([1.0, 0.0, 0.0]), np.pi / 2
    )
    X[:3, 3] = [-0.6, -0.53, 1.04]
    c = top_face_corners()
    P = (X[:3, :3] @ c.T).T + X[:3, 3]
    fit = corner_pose(P, c)
    np.testing.assert_allclose(fit.X_WI, X, atol=1e-12)
    assert fit.residual_m < 1e-12
    moved = P + np.array([[1e-3, 0, 0], [-1e-3, 0, 0], [0, 0, 0], [0, 0, 0]])
    # two corners 1 mm off: the rigid fit spreads it, leaving an RMS below 1 mm but above zero
    assert 1e-4 < corner_pose(moved, c).residual_m < 1e-3


def test_levelling_turns_the_handle_face_up_about_the_shaft() -> None:
    X = np.eye(4)
    X[:3, :3] = axis_angle(np.array([0.0, 1.0, 0.0]), 0.3) @ axis_angle(
        np.array([1.0, 0.0, 0.0]), np.pi / 2
    )
    out = levelled(X)
    np.testing.assert_allclose(out[:3, 2], X[:3, 2], atol=1e-12)
    assert out[2, 1] == pytest.approx(np.sqrt(1.0 - X[2, 2] ** 2))
    np.testing.assert_allclose(out[:3, :3] @ out[:3, :3].T, np.eye(3), atol=1e-12)


def test_a_port_frame_has_its_z_on_the_axis_and_x_along_world_x() -> None:
    axis = np.array([-0.9, 0.1, 0.42])
    X = port_frame(np.array([0.5, 0.1, 1.3]), axis)
    np.testing.assert_allclose(X[:3, 2], axis / np.linalg.norm(axis), atol=1e-12)
    # x lies in the plane of world x and the axis (world x made perpendicular to z)
    assert X[:3, 0] @ np.cross(X[:3, 2], [1.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)
    assert X[0, 0] > 0.0
    np.testing.assert_allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(X[:3, :3]) == pytest.approx(1.0)
