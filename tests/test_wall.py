"""The abdominal wall in MuJoCo: lambda e_s toward the fulcrum, applied where the shaft crosses."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt
import pytest

from trocar.errors import TrocarError, UnknownNameError
from trocar.rcm.frames import tool_rotation
from trocar.rcm.metrics import rcm_error, rcm_error_vector
from trocar.robots import asset_path, instrument, scene
from trocar.sim import World
from trocar.sim.wall import AbdominalWall

STIFFNESS = 500.0
X_WF = np.asarray(scene.X_WF[1])  # port F2
NAME = "instrument_1"


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(asset_path("scene")))


def place(
    model: mujoco.MjModel,
    *,
    offset_F: npt.ArrayLike,
    direction_F: npt.ArrayLike,
    depth: float,
) -> tuple[mujoco.MjData, np.ndarray, np.ndarray]:
    """Put instrument_1 so that its shaft crosses the wall plane at O_F + R_WF offset_F.

    ``depth`` is the crossing's distance from the shaft's handle end along the shaft [m].
    Returns the data (after mj_forward), the crossing and the shaft direction in W.
    """
    data = mujoco.MjData(model)
    R_WF = X_WF[:3, :3]
    crossing = X_WF[:3, 3] + R_WF @ np.asarray(offset_F, dtype=float)
    R_WI = R_WF @ tool_rotation(direction_F)
    d = R_WI[:, 2]
    a = model.jnt_qposadr[model.body(NAME).jntadr[0]]
    data.qpos[a : a + 3] = crossing - depth * d
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, R_WI.reshape(-1))
    data.qpos[a + 3 : a + 7] = quat
    mujoco.mj_forward(model, data)
    return data, crossing, d


def tilted(angle_deg: float, azimuth_deg: float) -> np.ndarray:
    t, b = np.deg2rad(angle_deg), np.deg2rad(azimuth_deg)
    return np.array([np.sin(t) * np.cos(b), np.sin(t) * np.sin(b), -np.cos(t)])


def dofs(model: mujoco.MjModel) -> slice:
    adr = int(model.jnt_dofadr[model.body(NAME).jntadr[0]])
    return slice(adr, adr + 6)


def test_the_force_is_lambda_e_s_toward_the_fulcrum_with_the_torque_of_its_crossing(
    model: mujoco.MjModel,
) -> None:
    offset_F = np.array([0.0008, -0.0003, 0.0])
    data, crossing, d = place(model, offset_F=offset_F, direction_F=tilted(3.0, 200.0), depth=0.25)
    wall = AbdominalWall(model, instrument=NAME, X_WF=X_WF, stiffness=STIFFNESS)
    result = wall.apply(data)

    O_F = X_WF[:3, 3]
    e_s = float(np.linalg.norm(offset_F))
    assert result.active
    np.testing.assert_allclose(result.crossing, crossing, atol=1e-12)
    assert result.e_s == pytest.approx(e_s, abs=1e-12)
    assert result.depth == pytest.approx(0.25, abs=1e-12)
    assert result.magnitude == pytest.approx(STIFFNESS * e_s, rel=1e-9)
    np.testing.assert_allclose(result.force, STIFFNESS * (O_F - crossing), atol=1e-12)

    # Along the error direction: the part normal to the shaft is lambda times the RCM error
    # vector, so e_rcm = e_s sin(angle of f to the shaft) exactly. The paper's e_s = e / cos(gamma)
    # (gamma: angle of the error to the wall) is exact only for an offset in the tilt plane; here
    # (offset 69 deg off it, 3 deg tilt) it is good to 1e-6.
    p = data.site(f"{NAME}_axis").xpos
    e_vec = rcm_error_vector(O_F, p, d)
    normal_part = result.force - (result.force @ d) * d
    np.testing.assert_allclose(normal_part, STIFFNESS * e_vec, atol=1e-12)
    e_rcm = float(rcm_error(O_F, p, d))
    sin_angle = np.linalg.norm(np.cross(result.force, d)) / result.magnitude
    assert result.magnitude == pytest.approx(STIFFNESS * e_rcm / sin_angle, rel=1e-9)
    z = X_WF[:3, 2]
    cos_gamma = np.linalg.norm(e_vec - (e_vec @ z) * z) / np.linalg.norm(e_vec)
    assert result.magnitude == pytest.approx(STIFFNESS * e_rcm / cos_gamma, rel=1e-5)

    # The analytic wrench at the COM, mapped to the free joint: translation dofs take f (world),
    # rotation dofs the torque about the body origin in the body frame.
    com = data.body(NAME).xipos
    torque_com = np.cross(crossing - com, result.force)
    np.testing.assert_allclose(result.torque, torque_com, atol=1e-12)
    origin = data.body(NAME).xpos
    R_WI = data.body(NAME).xmat.reshape(3, 3)
    expected = np.concatenate(
        [result.force, R_WI.T @ (torque_com + np.cross(com - origin, result.force))]
    )
    np.testing.assert_allclose(data.qfrc_applied[dofs(model)], expected, atol=1e-12)
    # The wall touches nothing else.
    others = np.ones(model.nv, dtype=bool)
    others[dofs(model)] = False
    assert np.all(data.qfrc_applied[others] == 0.0)


def test_a_shaft_through_the_fulcrum_feels_no_force(model: mujoco.MjModel) -> None:
    data, _, _ = place(model, offset_F=np.zeros(3), direction_F=tilted(20.0, 30.0), depth=0.3)
    result = AbdominalWall(model, instrument=NAME, X_WF=X_WF).apply(data)
    assert result.active
    assert result.e_s == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(result.force, 0.0, atol=1e-9)
    np.testing.assert_allclose(data.qfrc_applied, 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "depth",
    [instrument.SHAFT_LENGTH + 0.02, -0.05],
    ids=["tip_above_the_wall", "handle_at_the_wall"],
)
def test_no_force_unless_the_shaft_itself_crosses_the_wall(
    model: mujoco.MjModel, depth: float
) -> None:
    data, _, _ = place(model, offset_F=[0.002, 0.0, 0.0], direction_F=tilted(2.0, 0.0), depth=depth)
    data.qfrc_applied[:] = 1.0  # a stale value the wall must overwrite on its own dofs
    result = AbdominalWall(model, instrument=NAME, X_WF=X_WF).apply(data)
    assert not result.active
    assert result.magnitude == 0.0
    assert np.all(data.qfrc_applied[dofs(model)] == 0.0)


def test_a_crossing_beyond_the_capture_radius_is_not_in_the_port(model: mujoco.MjModel) -> None:
    data, _, _ = place(model, offset_F=[0.05, 0.0, 0.0], direction_F=tilted(0.0, 0.0), depth=0.2)
    result = AbdominalWall(model, instrument=NAME, X_WF=X_WF, capture_radius=0.03).apply(data)
    assert not result.active
    assert result.e_s == pytest.approx(0.05, abs=1e-12)


def test_one_physics_step_with_the_wall_gives_no_mujoco_warnings(model: mujoco.MjModel) -> None:
    data, _, _ = place(
        model, offset_F=[0.0008, 0.0, 0.0], direction_F=tilted(3.0, 180.0), depth=0.25
    )
    wall = AbdominalWall(model, instrument=NAME, X_WF=X_WF)
    before = wall.apply(data)
    mujoco.mj_step(model, data)
    after = wall.apply(data)
    assert sum(data.warning[i].number for i in range(len(data.warning))) == 0
    assert np.all(np.isfinite(data.qpos))
    assert before.active
    assert after.active
    wall.release(data)
    assert np.all(data.qfrc_applied == 0.0)


def test_invalid_names_and_parameters_are_rejected(model: mujoco.MjModel) -> None:
    with pytest.raises(UnknownNameError, match="instrument_1, instrument_2"):
        AbdominalWall(model, instrument="scalpel", X_WF=X_WF)
    with pytest.raises(TrocarError, match="stiffness"):
        AbdominalWall(model, instrument=NAME, X_WF=X_WF, stiffness=-1.0)


def test_the_wall_runs_inside_the_physics_world_without_warnings() -> None:
    with World(seed=0) as world:
        d = world.data
        assert d is not None
        offset_F, direction_F = np.array([0.0008, 0.0, 0.0]), tilted(3.0, 180.0)
        placed, _, _ = place(world.model, offset_F=offset_F, direction_F=direction_F, depth=0.25)
        a = world.model.jnt_qposadr[world.model.body(NAME).jntadr[0]]
        d.qpos[a : a + 7] = placed.qpos[a : a + 7]
        mujoco.mj_forward(world.model, d)
        wall = AbdominalWall(world.model, instrument=NAME, X_WF=X_WF, stiffness=STIFFNESS)
        for _ in range(5):
            result = wall.apply(d)
            world.step(np.zeros(7))
        assert result.active
        assert result.magnitude == pytest.approx(STIFFNESS * result.e_s, rel=1e-9)
        assert world.mujoco_warnings == 0
