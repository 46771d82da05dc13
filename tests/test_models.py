"""The MJCF models compile, step cleanly and have the geometry, couplings and sensors we claim."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from trocar.kinematics import elbow_up, fk, ik
from trocar.robots import asset_path, bh282, iiwa14, instrument, scene

G = 9.81

# The paper's layout, typed in again here so that a slip in scene.py cannot hide.
PORTS = {
    "F1": ([0.526212, 0.213600, 1.341008], -0.477707),
    "F2": ([0.529996, 0.059271, 1.398114], -0.271542),
    "F3": ([0.523540, -0.108797, 1.398272], +0.305399),
    "F4": ([0.523540, -0.259344, 1.335326], +0.557652),
}


def load(name: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(asset_path(name)))
    return model, mujoco.MjData(model)


def rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def warnings_of(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(len(data.warning))
        if data.warning[i].number
    }


@pytest.mark.parametrize(
    ("name", "module"),
    [("bh282", bh282), ("instrument", instrument), ("scene", scene)],
)
def test_generated_assets_are_current(name: str, module: object) -> None:
    writer: Callable[[], str] = module.mjcf
    assert asset_path(name).read_text() == writer(), f"run python -m trocar.robots.{name}"


@pytest.mark.parametrize("name", ["iiwa14", "bh282", "instrument", "scene"])
def test_model_steps_one_second_under_random_controls_without_warnings(name: str) -> None:
    model, data = load(name)
    rng = np.random.default_rng(0)
    motors = [i for i in range(model.nu) if model.actuator(i).name.startswith("iiwa_motor")]
    servos = [i for i in range(model.nu) if i not in motors]
    arm_dofs = [model.jnt_dofadr[model.actuator_trnid[i, 0]] for i in motors]
    lo, hi = model.actuator_ctrlrange.T
    for step in range(round(1.0 / model.opt.timestep)):
        if step % 100 == 0 and servos:
            data.ctrl[servos] = rng.uniform(lo[servos], hi[servos])
        if motors:
            # Gravity compensation plus 2 % of the torque limit as random torque.
            noise = 0.02 * hi[motors] * rng.uniform(-1.0, 1.0, len(motors))
            data.ctrl[motors] = data.qfrc_bias[arm_dofs] + noise
        mujoco.mj_step(model, data)
    assert warnings_of(data) == {}
    assert np.isfinite(data.qpos).all()
    assert np.isfinite(data.qvel).all()
    if name == "scene":
        for X_WI, body in zip(scene.X_WI, scene.INSTRUMENT_NAMES, strict=True):
            drift = np.linalg.norm(data.body(body).xpos - X_WI[:3, 3])
            assert drift < 1e-3, f"{body} did not rest on the table: moved {drift} m"


def colour_counts(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int]:
    """Blue-ish and green-ish pixels of a 320 x 240 overview image."""
    renderer = mujoco.Renderer(model, 240, 320)
    try:
        renderer.update_scene(data, camera=scene.OVERVIEW_CAMERA)
        image = renderer.render().astype(int)
    finally:
        renderer.close()
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    blue = (b > 120) & (b > r + 60) & (b > g + 40)
    green = (g > 100) & (g > r + 50) & (g > b + 50)
    return int(blue.sum()), int(green.sum())


def test_scene_renders_the_blue_instruments_and_the_green_phantom() -> None:
    model, data = load("scene")
    mujoco.mj_forward(model, data)
    for name in scene.INSTRUMENT_NAMES:  # the handles' code bands cover part of the blue
        model.geom_rgba[model.geom(f"{name}_code").id, 3] = 0.0
        model.mat_rgba[model.geom(f"{name}_code").matid[0], 3] = 0.0
    blue, green = colour_counts(model, data)
    assert blue > 200, f"only {blue} blue pixels"
    assert green > 800, f"only {green} green pixels"
    # The colours come from those objects: hiding them removes them from the image.
    for i in range(model.ngeom):
        name = model.body(model.geom_bodyid[i]).name
        if name == "phantom" or name.startswith("instrument_"):
            model.geom_rgba[i, 3] = 0.0
    assert colour_counts(model, data) == (0, 0)


def test_ports_sit_at_the_reference_poses_with_z_the_outward_normal() -> None:
    model, data = load("scene")
    mujoco.mj_forward(model, data)
    for k, (port, (p, angle)) in enumerate(PORTS.items()):
        site = data.site(f"fulcrum_{port}")
        np.testing.assert_allclose(site.xpos, p, atol=1e-9)
        np.testing.assert_allclose(site.xmat.reshape(3, 3), rot_x(angle), atol=1e-9)
        np.testing.assert_allclose(scene.X_WF[k, :3, 3], p, atol=1e-15)
        np.testing.assert_allclose(scene.X_WF[k, :3, :3], rot_x(angle), atol=1e-15)


def probe_model() -> tuple[mujoco.MjModel, mujoco.MjData, int, int, list[int]]:
    """The scene with a mocap probe: a 10 mm shaft and a 0.1 mm sphere."""
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(
        name="probe_shaft",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.005, 0.06, 0],
        contype=0,
        conaffinity=0,
    )
    point = spec.worldbody.add_body(name="point", mocap=True)
    point.add_geom(
        name="probe_point",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[1e-4, 0, 0],
        contype=0,
        conaffinity=0,
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    phantom = model.body("phantom").id
    walls = [i for i in range(model.ngeom) if model.geom_bodyid[i] == phantom]
    return model, data, model.geom("probe_shaft").id, model.geom("probe_point").id, walls


def clearance(model: mujoco.MjModel, data: mujoco.MjData, geom: int, others: list[int]) -> float:
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(model, data, geom, g, 0.05, fromto) for g in others)


def place_shaft(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    k: int,
    *,
    tilt: float,
    azimuth: float,
    offset: float,
) -> None:
    """Put the probe shaft through port k: tilted by ``tilt`` [rad] about the port site toward
    ``azimuth`` [rad] (about z_F from x_F), or shifted by ``offset`` [m] toward it."""
    R, p = scene.X_WF[k, :3, :3], scene.X_WF[k, :3, 3]
    toward = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    R_tilt = np.zeros(9)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.cross([0.0, 0.0, 1.0], toward), tilt)
    mujoco.mju_quat2Mat(R_tilt, quat)
    mujoco.mju_mat2Quat(quat, (R @ R_tilt.reshape(3, 3)).ravel())
    data.mocap_quat[0] = quat
    data.mocap_pos[0] = p + offset * (R @ toward)
    mujoco.mj_kinematics(model, data)


def port_clearance(k: int, *, tilt: float = 0.0, offset: float = 0.0) -> float:
    """Smallest distance [m] between the 10 mm probe shaft and the phantom over 48 azimuths."""
    model, data, shaft, _, walls = PROBE
    worst = np.inf
    for azimuth in np.linspace(0.0, 2 * np.pi, 48, endpoint=False):
        place_shaft(model, data, k, tilt=tilt, azimuth=azimuth, offset=offset)
        worst = min(worst, clearance(model, data, shaft, walls))
    return worst


PROBE = probe_model()


@pytest.mark.parametrize("k", range(4))
def test_a_10mm_shaft_passes_each_port_on_axis_and_touches_the_rim_4mm_off(k: int) -> None:
    # The narrowest rim layer has inradius r(h) = 5 mm / cos(47 deg) + 1 mm tan(47 deg).
    r_min = float(scene.port_rim_radii()[0])
    assert r_min == pytest.approx(0.0084038, abs=1e-7)
    assert port_clearance(k) == pytest.approx(r_min - 0.005, abs=2e-6)
    assert port_clearance(k, offset=0.003) == pytest.approx(r_min - 0.008, abs=2e-6)
    assert port_clearance(k, offset=0.004) < -0.0005


@pytest.mark.parametrize("k", range(4))
def test_a_10mm_shaft_pivots_40_degrees_about_each_port_but_not_55(k: int) -> None:
    assert port_clearance(k, tilt=np.deg2rad(40.0)) > 0.0003
    assert port_clearance(k, tilt=np.deg2rad(55.0)) < -0.001
    if scene.PORT_NAMES[k] != "F3":  # F3 is 19 mm from the phantom's top corner: see the report
        assert port_clearance(k, tilt=np.deg2rad(45.0)) > 0.0002
        assert port_clearance(k, tilt=np.deg2rad(48.0)) < 0.0


def test_the_phantom_wall_is_solid_beside_each_port_and_its_surface_holds_the_port() -> None:
    model, data, _, point, walls = probe_model()
    for k in range(4):
        R, p = scene.X_WF[k, :3, :3], scene.X_WF[k, :3, 3]
        for side in (R[:, 0], -R[:, 0], R[:, 1], -R[:, 1]):
            depths = {}
            for depth in (-0.001, 0.001, 0.009, 0.011):  # along -z_F, into the body
                data.mocap_pos[1] = p + 0.02 * side - depth * R[:, 2]
                mujoco.mj_kinematics(model, data)
                depths[depth] = clearance(model, data, point, walls)
            assert depths[-0.001] > 0.0005  # outside, 1 mm above the surface
            assert depths[0.001] < 0.0  # inside the wall
            assert depths[0.009] < 0.0  # still inside: the wall is 10 mm thick
            assert depths[0.011] > 0.0  # through it, in the body cavity


def test_instruments_are_free_bodies_with_tip_and_axis_sites() -> None:
    model, data = load("scene")
    mujoco.mj_forward(model, data)
    welded = {int(model.eq_obj1id[i]) for i in range(model.neq)}
    welded |= {int(model.eq_obj2id[i]) for i in range(model.neq)}
    for k, name in enumerate(scene.INSTRUMENT_NAMES):
        body = model.body(name)
        assert body.parentid[0] == 0
        assert body.jntnum[0] == 1
        assert model.jnt_type[body.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
        assert body.id not in welded
        assert model.body_subtreemass[body.id] == pytest.approx(0.2, abs=1e-12)
        axis = data.site(f"{name}_axis")
        tip = data.site(f"{name}_tip")
        z_axis = axis.xmat.reshape(3, 3)[:, 2]
        along = tip.xpos - axis.xpos
        assert along @ z_axis == pytest.approx(instrument.SHAFT_LENGTH, abs=1e-12)
        np.testing.assert_allclose(np.cross(along, z_axis), 0.0, atol=1e-12)
        np.testing.assert_allclose(axis.xpos, scene.X_WI[k, :3, 3], atol=1e-12)
        np.testing.assert_allclose(z_axis, [0.0, -1.0, 0.0], atol=1e-12)


def test_instrument_has_the_reference_size_and_mass() -> None:
    model, _ = load("instrument")
    assert model.body_subtreemass[0] == pytest.approx(0.2, abs=1e-12)
    shaft = model.geom("instrument_shaft")
    assert 2 * shaft.size[0] == pytest.approx(0.010, abs=1e-15)
    assert 0.45 <= instrument.TOTAL_LENGTH <= 0.57
    handle = model.geom("instrument_handle")
    np.testing.assert_allclose(2 * handle.size, instrument.HANDLE_SIZE, atol=1e-15)
    r, g, b, _ = model.mat_rgba[shaft.matid[0]]
    assert b > 0.8  # blue
    assert r < 0.2
    assert g < 0.3


def test_arm_and_hand_in_the_scene_are_the_standalone_models_on_the_flange() -> None:
    model, data = load("scene")
    rng = np.random.default_rng(5)
    arm = [model.joint(n).qposadr[0] for n in iiwa14.JOINT_NAMES]
    for _ in range(50):
        q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX)
        data.qpos[arm] = q
        mujoco.mj_kinematics(model, data)
        flange = data.site(iiwa14.FLANGE_SITE)
        X_WE = np.eye(4)
        X_WE[:3, :3], X_WE[:3, 3] = flange.xmat.reshape(3, 3), flange.xpos
        np.testing.assert_allclose(X_WE, scene.X_WB @ fk(q), atol=1e-12)
        palm = data.body(bh282.PALM_BODY)
        X_WH = np.eye(4)
        X_WH[:3, :3], X_WH[:3, 3] = palm.xmat.reshape(3, 3), palm.xpos
        np.testing.assert_allclose(np.linalg.inv(X_WE) @ X_WH, bh282.X_EH, atol=1e-12)
    assert [model.actuator(i).name for i in range(model.nu)] == [
        *(f"iiwa_motor_{i}" for i in range(1, 8)),
        *bh282.ACTUATOR_NAMES,
    ]


def test_every_instrument_handle_is_reachable_by_a_top_down_grasp() -> None:
    """Analytic IK over the arm angle: joint limits, elbow up, arm and palm collision-free."""
    model, data = load("scene")
    robot = {
        i
        for i in range(model.ngeom)
        if model.body(model.geom_bodyid[i]).name.startswith(("iiwa", "bh_mount", "bh_palm"))
    }
    X_HG = np.eye(4)
    X_HG[2, 3] = bh282.GRASP_CENTER_Z
    X_EG = bh282.X_EH @ X_HG
    for X_WI in scene.X_WI:
        X_WG = np.eye(4)
        X_WG[:3, :3] = np.diag([1.0, -1.0, -1.0])  # palm z pointing down
        X_WG[:3, 3] = X_WI[:3, :3] @ instrument.P_I_HANDLE + X_WI[:3, 3]
        X_BE = np.linalg.inv(scene.X_WB) @ X_WG @ np.linalg.inv(X_EG)
        found = 0
        for psi in np.linspace(-np.pi, np.pi, 37):
            solution = ik(X_BE, psi)
            for q in solution.q[solution.within_limits]:
                if not elbow_up(q):
                    continue
                data.qpos[:7] = q
                mujoco.mj_forward(model, data)
                hits = [
                    c
                    for c in data.contact[: data.ncon]
                    if (c.geom1 in robot or c.geom2 in robot) and c.dist < -1e-4
                ]
                if hits:
                    continue
                np.testing.assert_allclose(
                    data.site(bh282.GRASP_CENTER_SITE).xpos, X_WG[:3, 3], atol=1e-9
                )
                found += 1
        assert found > 10, f"no top-down grasp of the handle at {X_WG[:3, 3]}"


def test_hand_has_8_joints_4_actuators_and_weighs_about_1kg() -> None:
    model, _ = load("bh282")
    assert [model.joint(i).name for i in range(model.njnt)] == list(bh282.JOINT_NAMES)
    assert [model.actuator(i).name for i in range(model.nu)] == list(bh282.ACTUATOR_NAMES)
    assert model.body_subtreemass[0] == pytest.approx(1.0, abs=0.03)
    np.testing.assert_allclose(2 * model.geom("bh_palm_geom").size, [0.089, 0.089, 0.06])
    for name in bh282.PROXIMAL_JOINTS:
        np.testing.assert_allclose(model.joint(name).range, [0.0, np.deg2rad(140)], atol=1e-15)
    for name in bh282.DISTAL_JOINTS:
        np.testing.assert_allclose(model.joint(name).range, [0.0, np.deg2rad(48)], atol=1e-15)


def hand_at(ctrl: list[float], *, seconds: float = 1.5, obstacle: bool = False) -> mujoco.MjData:
    spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
    if obstacle:
        # A fixed block over finger 3's proximal link, 35 mm out from its joint.
        z = bh282.X_EH[2, 3] + bh282.X_HK[2, 2, 3]
        spec.worldbody.add_geom(
            name="blocker",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.02, 0.01, 0.01],
            pos=[0.0, -0.085, z + 0.035],
        )
    model = spec.compile()
    data = mujoco.MjData(model)
    data.ctrl[:] = ctrl
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert warnings_of(data) == {}
    return data


def test_one_spread_actuator_moves_fingers_1_and_2_mirrored() -> None:
    for spread in (0.4, 1.2, 2.5):
        data = hand_at([spread, 0.0, 0.0, 0.0])
        q1, q2 = data.joint("bh_f1_spread").qpos[0], data.joint("bh_f2_spread").qpos[0]
        assert q1 == pytest.approx(spread, abs=0.01)
        assert q2 == pytest.approx(-q1, abs=1e-3)


def test_distal_joint_follows_a_third_of_the_proximal_in_free_motion() -> None:
    for flex in (0.5, 1.0, 1.5):
        data = hand_at([0.0, flex, flex, flex])
        for finger in bh282.FINGERS:
            proximal = data.joint(f"bh_{finger}_proximal").qpos[0]
            distal = data.joint(f"bh_{finger}_distal").qpos[0]
            assert proximal == pytest.approx(flex, abs=0.02)
            assert distal == pytest.approx(proximal / 3, abs=0.015)
    data = hand_at([0.0, 0.0, 0.0, 2.3])  # one finger almost closed, alone
    assert data.joint("bh_f3_proximal").qpos[0] == pytest.approx(2.3, abs=0.02)
    assert data.joint("bh_f3_distal").qpos[0] == pytest.approx(2.3 / 3, abs=0.015)


def test_distal_joint_keeps_closing_when_the_proximal_link_is_blocked() -> None:
    data = hand_at([0.0, 0.0, 0.0, float(bh282.PROXIMAL_RANGE[1])], obstacle=True)
    proximal = data.joint("bh_f3_proximal").qpos[0]
    distal = data.joint("bh_f3_distal").qpos[0]
    assert proximal < 0.45  # stopped by the block
    # Free motion would give proximal / 3 < 0.15; the coupling spring yields 3 F / (4 k).
    expected = proximal / 3 + 3 * bh282.FLEX_FORCE_MAX / (4 * bh282.COUPLING_STIFFNESS)
    assert distal == pytest.approx(expected, abs=0.01)
    assert distal > 0.7


def test_touch_sensors_cover_three_finger_pads_and_the_palm_in_documented_order() -> None:
    model, _ = load("bh282")
    touch = [
        i for i in range(model.nsensor) if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_TOUCH
    ]
    assert len(touch) == 4 * 24 == len(bh282.TACTILE_SENSORS)
    assert [model.sensor(i).name for i in touch] == list(bh282.TACTILE_SENSORS)
    for i in touch:
        site = model.sensor_objid[i]
        assert model.site_type[site] == mujoco.mjtGeom.mjGEOM_BOX
        pad = model.sensor(i).name.split("_")[1]
        body = model.body(model.site_bodyid[site]).name
        assert body == ("bh_palm" if pad == "palm" else f"bh_{pad}_distal")


def test_palm_cells_read_the_weight_of_a_resting_load() -> None:
    spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
    mass = 0.5
    face = bh282.X_EH[2, 3] + bh282.PALM_FACE_Z
    load_body = spec.worldbody.add_body(name="load", pos=[0.003, 0.002, face + 0.0101])
    load_body.add_freejoint()
    load_body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.025, 0.01], mass=mass)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1000):
        mujoco.mj_step(model, data)
    palm = [model.sensor(f"tactile_palm_{i:02d}").adr[0] for i in range(24)]
    assert data.sensordata[palm].sum() == pytest.approx(mass * G, rel=0.01)
    fingers = [model.sensor(n).adr[0] for n in bh282.TACTILE_SENSORS[:72]]
    assert np.all(data.sensordata[fingers] == 0.0)


def test_finger_pad_cells_read_the_weight_of_a_load_on_the_distal_pad() -> None:
    spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
    # Tilt the hand about x_H by the distal bend: finger 3's open pad then faces straight up.
    beta = bh282.DISTAL_BEND
    spec.body(bh282.MOUNT_BODY).quat = [np.cos(beta / 2), np.sin(beta / 2), 0.0, 0.0]
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    sites = [model.site(f"tactile_f3_{i:02d}").id for i in range(24)]
    centre = data.site_xpos[sites].mean(axis=0)
    np.testing.assert_allclose(data.site_xmat[sites[0]].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-12)
    mass = 0.2
    load_body = spec.worldbody.add_body(name="load", pos=centre + np.array([0.0, 0.0, 0.0051]))
    load_body.add_freejoint()
    load_body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.006, 0.015, 0.005], mass=mass)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1000):
        mujoco.mj_step(model, data)
    cells = [model.sensor(f"tactile_f3_{i:02d}").adr[0] for i in range(24)]
    others = [model.sensor(n).adr[0] for n in bh282.TACTILE_SENSORS if "f3" not in n]
    assert data.sensordata[cells].sum() == pytest.approx(mass * G, rel=0.01)
    assert np.all(data.sensordata[others] == 0.0)
    assert np.count_nonzero(data.sensordata[cells]) >= 2


def test_stereo_cameras_look_along_palm_z_40mm_apart_with_80_degrees_across() -> None:
    model, data = load("bh282")
    mujoco.mj_forward(model, data)
    left, right = (data.camera(n) for n in bh282.STEREO_CAMERAS)
    R_left = left.xmat.reshape(3, 3)
    np.testing.assert_allclose(-R_left[:, 2], [0.0, 0.0, 1.0], atol=1e-15)  # looks along +z_H
    np.testing.assert_allclose(right.xpos - left.xpos, [0.04, 0.0, 0.0], atol=1e-15)
    camera = model.camera(bh282.STEREO_CAMERAS[0])
    fovy = np.deg2rad(camera.fovy[0])
    fovx = 2 * np.arctan(1280 / 720 * np.tan(fovy / 2))
    assert np.rad2deg(fovx) == pytest.approx(80.0, abs=0.01)
    np.testing.assert_array_equal(model.cam_resolution[camera.id], [1280, 720])
    for site in (bh282.PALM_CENTER_SITE, bh282.GRASP_CENTER_SITE):
        assert data.site(site).xpos[2] > bh282.X_EH[2, 3]
