"""Two-view geometry of perception: projection, triangulation, epipolar lines, robust 3-D lines."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.perception.camera import (
    PinholeCamera,
    epipolar_lines,
    fundamental,
    project,
    rays,
    triangulate,
)
from trocar.perception.stereo import centre_points, fit_line_3d, triangulate_centre_lines
from trocar.planning.scan import camera_frame


def stereo_pair(baseline: float = 0.04) -> tuple[PinholeCamera, PinholeCamera]:
    """A pair 0.7 m from the origin looking at it, the right camera ``baseline`` along x_C."""
    K = np.array([[762.7, 0.0, 639.5], [0.0, 762.7, 359.5], [0.0, 0.0, 1.0]])
    X_WL = camera_frame([0.1, 0.5, 0.5], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    X_WR = X_WL.copy()
    X_WR[:3, 3] += baseline * X_WL[:3, 0]
    return PinholeCamera(K, X_WL, 1280, 720), PinholeCamera(K, X_WR, 1280, 720)


def test_triangulation_recovers_known_points_exactly() -> None:
    left, right = stereo_pair()
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.2, 0.2, (50, 3))
    recovered = triangulate((left, right), (project(left, points), project(right, points)))
    np.testing.assert_allclose(recovered, points, atol=1e-9)


def test_triangulation_of_noisy_pixels_errs_by_the_stereo_depth_resolution() -> None:
    left, right = stereo_pair()
    rng = np.random.default_rng(4)
    points = rng.uniform(-0.05, 0.05, (2000, 3))
    sigma = 0.1  # [px]
    uv_l = project(left, points) + rng.normal(0.0, sigma, (2000, 2))
    uv_r = project(right, points) + rng.normal(0.0, sigma, (2000, 2))
    error = triangulate((left, right), (uv_l, uv_r)) - points
    depth = np.linalg.norm(left.X_WC[:3, 3])
    # Depth error std of a rectified pair: Z^2 / (f b) times the disparity noise sqrt(2) sigma.
    expected = depth**2 / (762.7 * 0.04) * np.sqrt(2.0) * sigma
    along = error @ left.X_WC[:3, 2]
    assert np.std(along) == pytest.approx(expected, rel=0.1)


def test_corresponding_pixels_lie_on_each_others_epipolar_lines() -> None:
    left, right = stereo_pair(0.1)
    points = np.random.default_rng(5).uniform(-0.2, 0.2, (20, 3))
    lines = epipolar_lines(fundamental(left, right), project(left, points))
    uv_r = project(right, points)
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", lines[:, :2], uv_r) + lines[:, 2], 0.0, atol=1e-8
    )


def test_rays_through_projected_points_pass_through_them() -> None:
    left, _ = stereo_pair()
    points = np.random.default_rng(6).uniform(-0.2, 0.2, (10, 3))
    d = rays(left, project(left, points))
    offset = points - left.X_WC[:3, 3]
    np.testing.assert_allclose(np.cross(d, offset), 0.0, atol=1e-12)


def test_robust_line_fit_ignores_outliers() -> None:
    rng = np.random.default_rng(8)
    direction = np.array([0.3, -0.9, 0.1]) / np.linalg.norm([0.3, -0.9, 0.1])
    point = np.array([0.1, -0.2, 1.0])
    t = rng.uniform(-0.2, 0.2, 400)
    P = point + np.outer(t, direction) + rng.normal(0.0, 1e-4, (400, 3))
    P[:40] += rng.uniform(-0.05, 0.05, (40, 3))  # 10 % gross outliers
    line = fit_line_3d(P)
    assert abs(line.direction @ direction) == pytest.approx(1.0, abs=1e-6)
    offset = line.point - point
    assert np.linalg.norm(offset - (offset @ direction) * direction) < 5e-5
    assert line.outliers >= 35
    assert line.residual_m == pytest.approx(np.sqrt(2) * 1e-4, rel=0.25)


def test_a_projected_strip_gives_the_3d_line_it_came_from() -> None:
    left, right = stereo_pair()
    a = np.array([0.0, 0.0, 0.0])
    direction = np.array([0.1, 1.0, 0.0]) / np.linalg.norm([0.1, 1.0, 0.0])
    samples = a + np.outer(np.linspace(-0.15, 0.15, 4000), direction)
    strips = []
    for camera in (left, right):
        uv = project(camera, samples)
        d = (uv[-1] - uv[0]) / np.linalg.norm(uv[-1] - uv[0])
        normal = np.array([-d[1], d[0]])
        lo, hi = np.floor(uv.min(axis=0)) - 6, np.ceil(uv.max(axis=0)) + 6
        grid = np.stack(np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1])), -1)
        grid = grid.reshape(-1, 2)
        t = (grid - uv[0]) @ d
        inside = (np.abs((grid - uv[0]) @ normal) <= 4.5) & (t >= 0) & (t <= (uv[-1] - uv[0]) @ d)
        strips.append((centre_points(grid[inside].astype(np.int64), uv[0], d), (uv[0], d)))
    points = triangulate_centre_lines(
        left, right, strips[0][0], strips[0][1], strips[1][0], strips[1][1]
    )
    line = fit_line_3d(points)
    assert abs(line.direction @ direction) > np.cos(np.deg2rad(0.2))
    offset = line.point - a
    assert np.linalg.norm(offset - (offset @ direction) * direction) < 3e-4


def test_centre_line_points_lie_on_the_3d_line_whose_images_they_are() -> None:
    """Points of one image's line, matched to the other image's line, triangulate onto the line.

    Each left pixel's ray meets the plane of the right image line on the 3-D line itself (and
    the other way round); the points agree with the linear triangulation of the pixel pairs.
    """
    left, right = stereo_pair()
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.uniform(-0.1, 0.1, 3)
        direction = rng.normal(size=3)
        direction[2] *= 0.2
        direction /= np.linalg.norm(direction)
        samples = a + np.outer(np.linspace(-0.1, 0.1, 50), direction)
        lines, pixels = [], []
        for camera in (left, right):
            uv = project(camera, samples)
            d = (uv[-1] - uv[0]) / np.linalg.norm(uv[-1] - uv[0])
            lines.append((uv[0], d))
            pixels.append(uv + rng.uniform(-3.0, 3.0, (len(uv), 1)) * d)  # slid along the line
        points = triangulate_centre_lines(left, right, pixels[0], lines[0], pixels[1], lines[1])
        assert len(points) == 100
        offset = points - a
        across = offset - np.outer(offset @ direction, direction)
        assert np.abs(across).max() < 1e-9
        # The same points by the linear triangulation of each pixel and its projection.
        np.testing.assert_allclose(
            triangulate((left, right), (project(left, points), project(right, points))),
            points,
            atol=1e-9,
        )
