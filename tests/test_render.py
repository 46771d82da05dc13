"""Offscreen rendering: intrinsics and camera poses agree with MuJoCo's depth and segmentation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.errors import TrocarError, UnknownNameError
from trocar.robots import scene
from trocar.sim.render import LookAt, Renderer, intrinsics
from trocar.sim.scene import SceneModel


@pytest.fixture(scope="module")
def rendered() -> tuple[SceneModel, Renderer]:
    model = SceneModel()
    mujoco.mj_forward(model.model, model.data)
    renderer = Renderer(model.model, 320, 240)
    yield model, renderer
    renderer.close()


def surface_points(model: SceneModel, geom: str, n: int = 25) -> np.ndarray:
    """Points on the top face of a box geom in the world [m]."""
    g = model.data.geom(geom)
    half = model.model.geom(geom).size
    R = g.xmat.reshape(3, 3)
    grid = np.linspace(-0.6, 0.6, 5)
    local = np.array([[a * half[0], b * half[1], half[2]] for a in grid for b in grid])
    return g.xpos + local @ R.T


def test_depth_at_projected_points_equals_their_camera_depth(rendered) -> None:
    model, renderer = rendered
    camera = renderer.camera(model.data, scene.OVERVIEW_CAMERA)
    depth = renderer.depth(model.data, scene.OVERVIEW_CAMERA)
    seg = renderer.segmentation(model.data, scene.OVERVIEW_CAMERA)
    table = model.model.geom("tool_table_top").id
    points = surface_points(model, "tool_table_top")
    uv = camera.project(points)
    P_C = (points - camera.X_WC[:3, 3]) @ camera.X_WC[:3, :3]
    hits = 0
    for (u, v), z in zip(uv, P_C[:, 2], strict=True):
        iu, iv = int(u), int(v)
        box = np.s_[iv : iv + 2, iu : iu + 2]
        if 0 <= iu < camera.width - 1 and 0 <= iv < camera.height - 1 and (seg[box] == table).all():
            hits += 1
            a, b = u - iu, v - iv
            d = depth[box]
            bilinear = (1 - b) * ((1 - a) * d[0, 0] + a * d[0, 1]) + b * (
                (1 - a) * d[1, 0] + a * d[1, 1]
            )
            assert bilinear == pytest.approx(z, abs=2e-3)
    assert hits >= 10


def test_look_at_target_projects_to_the_image_centre(rendered) -> None:
    model, renderer = rendered
    view = LookAt(target=(0.0, -0.5, 1.0), distance=1.5, azimuth_deg=60.0, elevation_deg=-30.0)
    camera = renderer.camera(model.data, view)
    np.testing.assert_allclose(camera.project([view.target])[0], [159.5, 119.5], atol=1e-9)
    depth = renderer.depth(model.data, view)
    assert np.isfinite(depth).all()
    image = renderer.rgb(model.data, view)
    assert image.shape == (240, 320, 3)
    assert image.std() > 5.0  # not a blank frame


def test_stereo_pair_has_the_hand_baseline_and_images(rendered) -> None:
    model, renderer = rendered
    pair = renderer.stereo(model.data)
    assert pair.baseline == pytest.approx(0.04, abs=1e-9)
    assert pair.left.shape == pair.right.shape == (240, 320, 3)
    K = intrinsics(320, 240, pair.left_camera.fovy_deg)
    np.testing.assert_allclose(pair.left_camera.K, K)
    R = pair.left_camera.X_WC[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_bad_camera_and_size_name_what_is_allowed(rendered) -> None:
    model, renderer = rendered
    with pytest.raises(UnknownNameError, match="stereo_left"):
        renderer.rgb(model.data, "nope")
    with pytest.raises(TrocarError, match="at least 1x1"):
        Renderer(model.model, 0, 10)
