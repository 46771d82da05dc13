"""The compiled residuals of the pose fits against the same quantities as numpy expressions."""

from __future__ import annotations

import numpy as np

from trocar.geometry.so3 import axis_angle
from trocar.perception.camera import PinholeCamera, project
from trocar.perception.fit_kernels import band_centroids, camera_map, view_distances


def exp_so3(w: np.ndarray) -> np.ndarray:
    """The rotation by the rotation vector w."""
    angle = float(np.linalg.norm(w))
    return np.asarray(axis_angle(w / angle, angle))


K = np.array([[900.0, 0.0, 640.0], [0.0, 900.0, 360.0], [0.0, 0.0, 1.0]])


def _camera(rng: np.random.Generator) -> PinholeCamera:
    """A camera about 0.8 m above the origin looking down, slightly turned."""
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ exp_so3(rng.normal(0.0, 0.1, 3))
    X[:3, 3] = rng.normal(0.0, 0.05, 3) + np.array([0.0, 0.0, 0.8])
    return PinholeCamera(K, X, 1280, 720)


def centroids(uv: np.ndarray) -> np.ndarray:
    """Area centroids (B, 2) of quadrilaterals (B, 4, 2): the shoelace formula as numpy."""
    x, y = uv[..., 0], uv[..., 1]
    xn, yn = np.roll(x, -1, axis=-1), np.roll(y, -1, axis=-1)
    cross = x * yn - xn * y
    area = cross.sum(axis=-1) / 2.0
    return np.stack([((x + xn) * cross).sum(axis=-1), ((y + yn) * cross).sum(axis=-1)], axis=-1) / (
        6.0 * area[..., None]
    )


def project_many(camera: PinholeCamera, points: np.ndarray) -> np.ndarray:
    """:func:`trocar.perception.camera.project` of points (..., 3)."""
    return project(camera, points.reshape(-1, 3)).reshape(*points.shape[:-1], 2)


def test_view_distances_equal_the_projected_lines_and_band() -> None:
    rng = np.random.default_rng(8)
    for _ in range(20):
        camera = _camera(rng)
        n, batch = int(rng.integers(1, 5)), 7
        points_I = rng.uniform(-0.05, 0.05, (2 * n + 4, 3))
        seen = rng.uniform(300.0, 900.0, (n, 2, 2))
        band = rng.uniform(300.0, 900.0, 2)
        R = np.stack([exp_so3(rng.normal(0.0, 0.3, 3)) for _ in range(batch)])
        p = rng.normal(0.0, 0.02, (batch, 3))
        far, offset = view_distances(*camera_map(camera), points_I, seen, band, R, p)
        for k in range(batch):
            world = points_I @ R[k].T + p[k]
            uv = project_many(camera, world)
            for g in range(n):
                a, b = uv[2 * g], uv[2 * g + 1]
                normal = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
                np.testing.assert_allclose(far[k, g], (seen[g] - a) @ normal, atol=1e-9)
            expected = centroids(uv[2 * n :][None])[0] - band
            np.testing.assert_allclose(offset[k], expected, atol=1e-9)


def test_band_centroids_are_the_projected_quadrilaterals_area_centroids() -> None:
    rng = np.random.default_rng(9)
    camera = _camera(rng)
    square = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    turns = [exp_so3(rng.normal(0.0, 0.5, 3)) for _ in range(50)]
    corners = np.stack([0.01 * square @ R.T + rng.normal(0.0, 0.05, 3) for R in turns])
    found = band_centroids(corners, *camera_map(camera))
    np.testing.assert_allclose(found, centroids(project_many(camera, corners)), atol=1e-9)
    # A square facing the camera squarely: its image is a square, the centroid its centre's image.
    facing = 0.01 * square @ camera.X_WC[:3, :3].T + camera.X_WC[:3, 3] + 0.5 * camera.X_WC[:3, 2]
    centre = camera.X_WC[:3, 3] + 0.5 * camera.X_WC[:3, 2]
    np.testing.assert_allclose(
        band_centroids(facing[None], *camera_map(camera))[0],
        project_many(camera, centre[None])[0],
        atol=1e-9,
    )
