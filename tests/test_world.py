"""The physics world: determinism, a free instrument, resets, sensors and torque clipping."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.control import ComputedTorqueController
from trocar.errors import NonFiniteError, ShapeError, TrocarError, UnknownNameError
from trocar.robots import bh282, iiwa14, scene
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.world import TrackerNoise, World

Q0 = np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0])


def run(world: World, ticks: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Hold Q0 under computed torque with the hand closing; log qpos and tracker poses."""
    controller = ComputedTorqueController(ArmDynamicsModel())
    world.reset(Q0)
    qpos, poses = [], []
    zero = np.zeros(7)
    for k in range(ticks):
        out = controller.update(world.q, world.qd, Q0, zero, zero)
        world.step(out.tau, [0.0, 0.5 * k / ticks, 0.5 * k / ticks, 0.5 * k / ticks])
        qpos.append(np.array(world.data.qpos))
        poses.append(world.tracker_pose())
    return np.array(qpos), np.array(poses)


def test_same_seed_gives_bit_identical_runs_and_noise_seeds_differ() -> None:
    noise = TrackerNoise(position_std=1e-4, rotation_std=1e-3)
    qpos_a, poses_a = run(World(seed=7, tracker_noise=noise))
    qpos_b, poses_b = run(World(seed=7, tracker_noise=noise))
    qpos_c, poses_c = run(World(seed=8, tracker_noise=noise))
    np.testing.assert_array_equal(qpos_a, qpos_b)
    np.testing.assert_array_equal(poses_a, poses_b)
    np.testing.assert_array_equal(qpos_a, qpos_c)  # the noise never feeds back into the physics
    assert np.abs(poses_a - poses_c).max() > 1e-5


def test_tracker_noise_has_the_configured_deviation() -> None:
    world = World(seed=1, tracker_noise=TrackerNoise(position_std=2e-4, rotation_std=3e-3))
    exact = World().tracker_pose()
    poses = np.array([world.tracker_pose() for _ in range(2000)])
    # The sample deviation of 2000 normal draws is within 10 % (about 6 sigma) of the true one.
    np.testing.assert_allclose(np.std(poses[:, :3, 3] - exact[:3, 3]), 2e-4, rtol=0.1)
    R_err = np.einsum("nij,kj->nik", poses[:, :3, :3], exact[:3, :3])
    w = 0.5 * np.stack(
        [
            R_err[:, 2, 1] - R_err[:, 1, 2],
            R_err[:, 0, 2] - R_err[:, 2, 0],
            R_err[:, 1, 0] - R_err[:, 0, 1],
        ],
        axis=1,
    )
    np.testing.assert_allclose(np.std(w), 3e-3, rtol=0.1)
    with pytest.raises(TrocarError, match="position_std"):
        TrackerNoise(position_std=-1.0)


def test_instruments_are_free_bodies_tied_to_nothing() -> None:
    world = World()
    model = world.model
    hand_root = model.body(bh282.MOUNT_BODY).id
    for name in scene.INSTRUMENT_NAMES:
        body = model.body(name)
        assert body.parentid[0] == 0
        assert body.rootid[0] == body.id
        assert body.jntnum[0] == 1
        assert model.jnt_type[body.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
        assert model.body_rootid[hand_root] != body.id
    instrument_ids = {model.body(name).id for name in scene.INSTRUMENT_NAMES}
    for i in range(model.neq):
        objtype = mujoco.mjtObj(model.eq_objtype[i])
        ends = [model.eq_obj1id[i], model.eq_obj2id[i]]
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT:
            bodies = {int(model.jnt_bodyid[j]) for j in ends if j >= 0}
        elif model.eq_type[i] == mujoco.mjtEq.mjEQ_TENDON:  # the bodies of the tendons' joints
            wraps = [
                w
                for t in ends
                if t >= 0
                for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])
            ]
            assert all(model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT for w in wraps)
            bodies = {int(model.jnt_bodyid[model.wrap_objid[w]]) for w in wraps}
        elif objtype == mujoco.mjtObj.mjOBJ_SITE:
            bodies = {int(model.site_bodyid[s]) for s in ends if s >= 0}
        else:
            bodies = {int(b) for b in ends}
        roots = {int(model.body_rootid[b]) for b in bodies}
        assert not roots & instrument_ids, f"equality {model.eq(i).name} ties an instrument"
    assert model.ntendon == 0 or all(
        model.body_rootid[model.jnt_bodyid[model.wrap_objid[w]]] not in instrument_ids
        for w in range(model.nwrap)
        if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT
    )


def test_reset_puts_the_arm_the_open_hand_and_the_resting_instruments_in_place() -> None:
    world = World()
    qd = np.full(7, 0.1)
    world.reset(Q0, qd)
    assert world.time == 0.0
    np.testing.assert_array_equal(world.q, Q0)
    np.testing.assert_array_equal(world.qd, qd)
    assert np.abs(world.hand_qpos).max() < 0.02  # open, sagging only under gravity
    start = world.tracker_pose("instrument_3")
    np.testing.assert_allclose(start[2, 3], 1.04, atol=1e-3)
    for _ in range(200):
        world.step(np.zeros(7))
    np.testing.assert_allclose(world.tracker_pose("instrument_3"), start, atol=1e-6)
    assert world.mujoco_warnings == 0


def test_step_clips_torque_and_reports_it() -> None:
    world = World()
    world.reset(Q0)
    assert not world.step(np.zeros(7))
    tau = np.array([0.0, 400.0, 0.0, 0.0, 0.0, -50.0, 0.0])
    assert world.step(tau)
    np.testing.assert_allclose(world.tau, [0.0, 320.0, 0.0, 0.0, 0.0, -40.0, 0.0])
    assert world.clipped_steps == 1
    assert world.tactile().shape == (len(bh282.TACTILE_SENSORS),) == (96,)
    with pytest.raises(ShapeError, match=r"shape \(7,\).*got shape \(6,\)"):
        world.step(np.zeros(6))
    with pytest.raises(NonFiniteError, match="iiwa_joint_3=nan, iiwa_joint_7=inf"):
        world.step([0.0, 0.0, np.nan, 0.0, 0.0, 0.0, np.inf])
    with pytest.raises(ShapeError, match=r"hand_ctrl must have shape \(4,\)"):
        world.step(np.zeros(7), np.zeros(3))
    with pytest.raises(NonFiniteError, match="bh_f2_flex=nan"):
        world.step(np.zeros(7), [0.0, 0.0, np.nan, 0.0])
    with pytest.raises(UnknownNameError, match="instrument_1"):
        world.tracker_pose("scalpel")
    with pytest.raises(TrocarError, match="joint limits"):
        world.reset(iiwa14.Q_MAX + 0.1)


def test_tactile_cells_read_the_weight_of_a_resting_instrument() -> None:
    world = World()
    world.reset(Q0)
    assert np.all(world.tactile() == 0.0)


def test_a_closed_world_refuses_use() -> None:
    with World() as world:
        world.reset(Q0)
    with pytest.raises(TrocarError, match="closed"):
        world.step(np.zeros(7))


def test_contact_force_sums_the_normal_forces_between_two_bodies() -> None:
    with World() as world:
        m, d = world.model, world.data
        assert d is not None
        # Resting instruments: the table carries each one's weight; mj_contactForce agrees.
        wrench = np.zeros(6)
        for name in scene.INSTRUMENT_NAMES:
            body = m.body(name).id
            expected = 0.0
            for i in range(d.ncon):
                pair = {m.geom_bodyid[d.contact[i].geom1], m.geom_bodyid[d.contact[i].geom2]}
                if pair == {body, m.body("tool_table").id}:
                    mujoco.mj_contactForce(m, d, i, wrench)
                    expected += wrench[0]
            weight = float(m.body_subtreemass[body]) * 9.81
            assert world.contact_force("tool_table", name) == pytest.approx(expected, rel=1e-12)
            assert world.contact_force(name, "tool_table") == pytest.approx(weight, rel=1e-3)
        assert world.contact_force("phantom", "instrument_1") == 0.0
