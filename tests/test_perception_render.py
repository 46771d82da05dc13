"""Perception on rendered images: detection against the segmentation, pose against the simulator.

One world and renderer at 1280 x 720 serve the module; each case places the instruments (they
settle under physics), renders the stereo pair from the table scan pose and perceives it from the
colour images and camera models alone.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.perception import estimate_instruments
from trocar.perception.handle_edges import HZ, handle_edges
from trocar.perception.line_groups import line_group
from trocar.perception.ports import estimate_ports
from trocar.planning.scan import phantom_scan
from trocar.robots import bh282, scene
from trocar.scenario.table import TablePlacement, TableSpec, instrument_poses
from trocar.sim.lighting import LightLevels, scale_lights
from trocar.sim.render import Renderer
from trocar.sim.scene import SceneModel
from trocar.task.perceive import SceneView, TableScene, pose_errors

#: Tolerances of one view (the benchmark measures the distribution).
POSITION_TOL = 2.5e-3
AXIS_TOL = np.deg2rad(1.0)
ROLL_TOL = np.deg2rad(3.0)


@pytest.fixture(scope="module")
def table() -> TableScene:
    scene_ = TableScene(1280, 720)
    yield scene_
    scene_.close()


def instrument_segmentation(table: TableScene, camera: str) -> dict[str, np.ndarray]:
    data = table.world.data
    seg = table.renderer.segmentation(data, camera)
    model = table.world.model
    out = {}
    for name in scene.INSTRUMENT_NAMES:
        body = model.body(name).id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
        out[name] = np.isin(seg, geoms)
    return out


def assert_located(view: SceneView, names: tuple[str, ...] = scene.INSTRUMENT_NAMES) -> None:
    for name in names:
        estimate = view.estimates[name]
        assert estimate.success, f"{name}: {estimate.reason}"
        errors = pose_errors(estimate.X_WI, view.truth[name])
        assert errors.position_m < POSITION_TOL, (name, errors)
        assert errors.axis_rad < AXIS_TOL, (name, errors)
        assert abs(errors.roll_rad) < ROLL_TOL, (name, errors)
        assert estimate.residual_m < 0.02


@pytest.mark.parametrize("light", [0.6, 1.4])
def test_jittered_instruments_are_found_named_and_located_under_dim_and_bright_light(
    table: TableScene, light: float
) -> None:
    spec = TableSpec(jitter_xy=0.03, jitter_yaw_deg=25.0)
    view = table.look(instrument_poses(spec, 11), light)
    assert_located(view)
    truth = instrument_segmentation(table, "stereo_left")
    for name in scene.INSTRUMENT_NAMES:
        found = view.estimates[name].left
        assert found is not None
        assert found.name == name
        overlap = (found.mask & truth[name]).sum() / (found.mask | truth[name]).sum()
        assert overlap > 0.9, (name, overlap)
        # The shaft's image direction points from the handle toward the projected tip.
        camera = view.pair.left_camera
        uv = camera.project(
            [
                view.truth[name][:3, 3],
                view.truth[name][:3, :3] @ [0, 0, 0.4] + view.truth[name][:3, 3],
            ]
        )
        d = (uv[1] - uv[0]) / np.linalg.norm(uv[1] - uv[0])
        assert d @ [np.cos(found.angle_rad), np.sin(found.angle_rad)] > np.cos(np.deg2rad(1.0))


def test_the_handles_long_edges_are_read_on_their_true_image_lines(table: TableScene) -> None:
    # Read where the simulator's pose predicts them; each edge's fitted line must lie within a
    # tenth of a pixel of the true edge's projection along its whole read length.
    view = table.look(instrument_poses(TableSpec(jitter_xy=0.03, jitter_yaw_deg=25.0), 5), 1.0)
    pair = view.pair
    read = 0
    for name in scene.INSTRUMENT_NAMES:
        X = view.truth[name]
        for k, (image, camera) in enumerate(
            ((pair.left, pair.left_camera), (pair.right, pair.right_camera))
        ):
            for edge in handle_edges(image, camera, X):
                ox, oy = edge.offset_I
                group = line_group(k, np.r_[ox, oy, -2 * HZ], np.r_[ox, oy, 0.0], edge.points)
                assert group is not None, (name, k, edge.offset_I)
                ends = camera.project(
                    (np.array([[ox, oy, -2 * HZ], [ox, oy, 0.0]]) @ X[:3, :3].T) + X[:3, 3]
                )
                d = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
                off = (group.points - ends[0]) @ np.array([-d[1], d[0]])
                assert np.max(np.abs(off)) < 0.1, (name, k, edge.offset_I, off)
                assert group.scatter_px < 0.25
                read += 1
    # Two top edges per handle and image, less those beside a side face seen too obliquely.
    assert read >= 3 * len(scene.INSTRUMENT_NAMES)


def test_instruments_whose_handles_nearly_touch_are_told_apart(table: TableScene) -> None:
    spec = TableSpec(
        (
            TablePlacement("instrument_1", [-0.6, -0.53], 0.0),
            TablePlacement("instrument_2", [-0.499, -0.53], 0.0),
            TablePlacement("instrument_3", [-0.2, -0.55], 10.0),
        )
    )
    view = table.look(instrument_poses(spec, 0), 1.0)
    assert_located(view)
    left = {n: e.left for n, e in view.estimates.items()}
    assert not (left["instrument_1"].mask & left["instrument_2"].mask).any()


@pytest.mark.parametrize(("flex", "fewest"), [(1.4, 4), (1.45, 0)])
def test_fingers_in_view_hide_instruments_but_give_no_wrong_pose(
    table: TableScene, flex: float, fewest: int
) -> None:
    # At 1.4 rad the fingers cross shafts in the images; at 1.45 rad they also cover a code band
    # of every instrument in one image or the other.
    view = table.look(instrument_poses(TableSpec(), 0), 1.0)
    world = table.world
    data = world.data
    for joint in bh282.PROXIMAL_JOINTS:
        data.qpos[world.model.joint(joint).qposadr[0]] = flex
    mujoco.mj_forward(world.model, data)
    pair = table.renderer.stereo(data)
    estimates = estimate_instruments(pair.left, pair.right, pair.left_camera, pair.right_camera)
    located = 0
    for name in scene.INSTRUMENT_NAMES:
        estimate = estimates[name]
        if estimate.success:
            located += 1
            errors = pose_errors(estimate.X_WI, view.truth[name])
            assert errors.position_m < POSITION_TOL, name
            assert errors.axis_rad < AXIS_TOL, name
        else:
            assert estimate.reason in ("not_detected", "not_identified")
            assert np.isnan(estimate.X_WI).all()
    assert located >= fewest


def test_the_four_port_openings_are_located_by_stereo() -> None:
    model = SceneModel()
    model.data.qpos[model.arm_qpos] = phantom_scan().q
    mujoco.mj_forward(model.model, model.data)
    levels = LightLevels.of(model.model)
    with Renderer(model.model, 1280, 720) as renderer:
        for light in (0.7, 1.3):
            scale_lights(model.model, light, levels)
            pair = renderer.stereo(model.data)
            ports = estimate_ports(pair.left, pair.right, pair.left_camera, pair.right_camera)
            assert [p.name for p in ports] == list(scene.PORT_NAMES)
            for port in ports:
                X = model.fulcrum_pose(port.name)
                assert np.linalg.norm(port.centre_m - X[:3, 3]) < 1.5e-3
                assert np.arccos(np.clip(port.axis @ X[:3, 2], -1, 1)) < np.deg2rad(5.0)


def test_light_scale_scales_the_image_brightness() -> None:
    model = SceneModel()
    mujoco.mj_forward(model.model, model.data)
    levels = LightLevels.of(model.model)
    with Renderer(model.model, 160, 120) as renderer:
        means = []
        for light in (0.5, 1.0):
            scale_lights(model.model, light, levels)
            means.append(renderer.rgb(model.data, scene.OVERVIEW_CAMERA).astype(float).mean())
    assert means[0] < 0.7 * means[1]
    scale_lights(model.model, 1.0, levels)
    np.testing.assert_array_equal(model.model.light_diffuse, levels.diffuse)
