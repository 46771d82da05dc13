"""The handle's long edges read to sub-pixel, and the pose refined on lines and band centres.

Synthetic: an anti-aliased step edge is drawn with each pixel's exact covered area (supersampled),
and a pose is projected exactly into a calibrated pair; the rendered case is in
``test_perception_render.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from trocar.geometry.so3 import axis_angle
from trocar.perception.camera import PinholeCamera, project
from trocar.perception.fit_kernels import band_centroids, camera_map
from trocar.perception.handle_edges import HX, HY, HZ, edge_points, visible_long_edges
from trocar.perception.line_groups import LineGroup, line_group
from trocar.perception.pose_fit import BAND_CORNERS_I, refine_pose

K = np.array([[762.7, 0.0, 639.5], [0.0, 762.7, 359.5], [0.0, 0.0, 1.0]])


def step_image(point: np.ndarray, normal: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """An image (120, 120, 3) of colour a where (x - point) . normal < 0, else b, area-weighted.

    Pixel (i, j) covers [j - 0.5, j + 0.5] x [i - 0.5, i + 0.5]; 16 x 16 samples per pixel.
    """
    n = 16
    offsets = (np.arange(n) + 0.5) / n - 0.5
    ys, xs = np.mgrid[0:120, 0:120]
    cover = np.zeros((120, 120))
    for dy in offsets:
        for dx in offsets:
            side = (xs + dx - point[0]) * normal[0] + (ys + dy - point[1]) * normal[1]
            cover += side < 0.0
    cover /= n * n
    image = cover[..., None] * a + (1.0 - cover[..., None]) * b
    return np.asarray(np.rint(image), dtype=np.uint8)


@pytest.mark.parametrize("angle_deg", [90.0, 63.4, 75.0, 116.6, 20.0])
def test_edge_points_lie_on_an_anti_aliased_edge(angle_deg: float) -> None:
    direction = np.array([np.cos(np.deg2rad(angle_deg)), np.sin(np.deg2rad(angle_deg))])
    normal = np.array([-direction[1], direction[0]])
    point = np.array([60.3, 59.8])
    image = step_image(
        point, normal, np.array([90.0, 150.0, 250.0]), np.array([240.0, 220.0, 190.0])
    )
    # Predicted 0.8 px off the true edge: the reading does not depend on the prediction.
    p0 = point - 45.0 * direction + 0.8 * normal
    p1 = point + 45.0 * direction + 0.8 * normal
    found = edge_points(image, p0, p1)
    assert len(found) > 50
    distance = (found - point) @ normal
    # Rounding each channel to 8 bits moves a pixel's coverage by at most 0.5 sqrt(3) / |b - a|;
    # a row sums 7 of them.
    contrast = float(np.linalg.norm([240.0 - 90.0, 220.0 - 150.0, 190.0 - 250.0]))
    assert np.max(np.abs(distance)) < 7 * 0.5 * np.sqrt(3.0) / contrast


def test_a_flat_side_is_required_and_no_contrast_gives_no_points() -> None:
    normal = np.array([1.0, 0.0])
    point = np.array([60.2, 60.0])
    same = step_image(
        point, normal, np.array([120.0, 120.0, 120.0]), np.array([125.0, 120.0, 118.0])
    )
    assert len(edge_points(same, np.array([60.0, 10.0]), np.array([60.0, 110.0]))) == 0
    image = step_image(
        point, normal, np.array([90.0, 150.0, 250.0]), np.array([240.0, 220.0, 190.0])
    )
    image[:, 63] = (0, 0, 0)  # an object two pixels outside the edge on one side
    assert len(edge_points(image, np.array([60.0, 10.0]), np.array([60.0, 110.0]))) == 0


def stereo_pair() -> tuple[PinholeCamera, PinholeCamera]:
    """Two cameras 4 cm apart looking down at the origin at 50 deg from 0.8 m."""
    tilt = np.deg2rad(50.0)
    # OpenCV axes: z along the view, y down in the image.
    z = np.array([0.0, np.cos(tilt), -np.sin(tilt)])
    x = np.array([1.0, 0.0, 0.0])
    R = np.column_stack([x, np.cross(z, x), z])
    cameras = []
    for dx in (-0.02, 0.02):
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = -0.8 * z + dx * x
        cameras.append(PinholeCamera(K, X, 1280, 720))
    return cameras[0], cameras[1]


def instrument_pose(yaw: float) -> np.ndarray:
    """An instrument resting on the table (y_I up), its shaft along world yaw."""
    X = np.eye(4)
    z = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y = np.array([0.0, 0.0, 1.0])
    X[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    X[:3, 3] = [0.01, -0.02, HY]
    return X


def exact_groups(X: np.ndarray, cameras: tuple[PinholeCamera, PinholeCamera]) -> list[LineGroup]:
    groups = []
    for k, camera in enumerate(cameras):
        lines = [(np.zeros(3), np.array([0.0, 0.0, 0.3]))]
        for ox, oy in visible_long_edges(X, camera):
            lines.append((np.array([ox, oy, -2 * HZ]), np.array([ox, oy, 0.0])))
        for start, end in lines:
            s = np.linspace(0.1, 0.9, 60)[:, None]
            P = (start + s * (end - start)) @ X[:3, :3].T + X[:3, 3]
            group = line_group(k, start, end, project(camera, P))
            assert group is not None
            groups.append(group)
    return groups


def band_centres(X: np.ndarray, cameras: tuple[PinholeCamera, PinholeCamera]) -> tuple:
    corners = BAND_CORNERS_I @ X[:3, :3].T + X[:3, 3]
    return tuple(band_centroids(corners[None], *camera_map(c))[0] for c in cameras)


@pytest.mark.parametrize("yaw_deg", [80.0, 100.0, 125.0])
def test_the_refinement_recovers_an_exactly_seen_pose(yaw_deg: float) -> None:
    cameras = stereo_pair()
    X = instrument_pose(np.deg2rad(yaw_deg))
    groups = exact_groups(X, cameras)
    assert len(groups) >= 4
    start = X.copy()
    start[:3, :3] = (
        axis_angle(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 0.01) @ X[:3, :3]
    )
    start[:3, 3] += [0.002, -0.001, 0.0015]
    found, used = refine_pose(start, cameras, groups, band_centres(X, cameras), (5000.0, 5000.0))
    assert used == len(groups)
    assert np.linalg.norm(found[:3, 3] - X[:3, 3]) < 1e-7
    assert np.linalg.norm(found[:3, :3] - X[:3, :3]) < 1e-6


def test_a_group_read_on_something_else_is_dropped() -> None:
    cameras = stereo_pair()
    X = instrument_pose(np.deg2rad(100.0))
    groups = exact_groups(X, cameras)
    wrong = groups[-1]
    normal = np.array(
        [-(wrong.points[1] - wrong.points[0])[1], (wrong.points[1] - wrong.points[0])[0]]
    )
    normal /= np.linalg.norm(normal)
    groups[-1] = LineGroup(
        wrong.camera, wrong.start_I, wrong.end_I, wrong.points + 2.0 * normal, wrong.weight, 0.05
    )
    found, used = refine_pose(X, cameras, groups, band_centres(X, cameras), (5000.0, 5000.0))
    assert used == len(groups) - 1
    assert np.linalg.norm(found[:3, 3] - X[:3, 3]) < 1e-7


def test_without_a_line_in_each_image_the_first_estimate_is_kept() -> None:
    cameras = stereo_pair()
    X = instrument_pose(np.deg2rad(100.0))
    left_only = [g for g in exact_groups(X, cameras) if g.camera == 0]
    start = X.copy()
    start[:3, 3] += 0.001
    found, used = refine_pose(start, cameras, left_only, band_centres(X, cameras), (5e3, 5e3))
    assert used == 0
    assert np.array_equal(found, start)


def test_the_visible_edges_face_the_camera() -> None:
    cameras = stereo_pair()
    X = instrument_pose(np.deg2rad(100.0))
    edges = visible_long_edges(X, cameras[0])
    # The top face is seen from above: both its long edges (the bottom ones are never read).
    assert sorted(edges) == [(-HX, HY), (HX, HY)]
    # Turned on its side (the top face toward -x, away from the left camera's view), only the
    # edges of the faces seen are read: the edge the camera sees from behind is not.
    rolled = X.copy()
    rolled[:3, :3] = X[:3, :3] @ axis_angle(np.array([0.0, 0.0, 1.0]), np.deg2rad(100.0))
    seen = visible_long_edges(rolled, cameras[0])
    assert len(seen) < 2
