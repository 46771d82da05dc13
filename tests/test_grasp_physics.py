"""A top-down grasp in physics lifts and holds an instrument by contacts and friction alone."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.control.computed_torque import ComputedTorqueController
from trocar.geometry.se3 import invert_pose
from trocar.geometry.so3 import rot_z
from trocar.planning.grasp import plan_top_down_grasp
from trocar.planning.trajectory import joint_move
from trocar.robots import bh282, scene
from trocar.scenario.table import TableSpec, instrument_poses
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.grasp import GraspResult, execute_grasp, palm_instrument
from trocar.sim.placement import place_instruments
from trocar.sim.world import CONTROL_PERIOD, World

pytestmark = pytest.mark.filterwarnings("error")


def grasp(instrument: str, shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> GraspResult:
    with World(instrument_name=instrument) as world:
        X_WI = world.tracker_pose()
        X_WI[:3, 3] += shift
        plan = plan_top_down_grasp(X_WI)
        assert plan.success, plan.reason
        assert plan.margin > 0.1
        world.reset(plan.q[0])
        return execute_grasp(world, plan)


def test_nothing_but_contacts_ties_the_instrument_to_the_hand() -> None:
    with World() as world:
        m = world.model
        hand = {b for b in range(m.nbody) if m.body(b).name.startswith("bh_")}
        for k in range(1, 5):
            body = m.body(f"instrument_{k}").id
            assert m.body_parentid[body] == 0  # a child of the world, not of the hand
            assert m.body_jntnum[body] == 1
            assert m.jnt_type[m.body_jntadr[body]] == 0  # free joint
        # The only equalities are inside the hand: its spread mirror (joint to joint) and its
        # worm drives' locks (each on one of its tendons, off until a motor has stopped).
        names = [m.equality(i).name for i in range(m.neq)]
        assert names == ["bh_spread_mirror", *(lock for lock, _ in bh282.LOCKS)]
        for i in range(m.neq):
            if m.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT:
                joints = {int(m.eq_obj1id[i]), int(m.eq_obj2id[i])}
            else:
                assert m.eq_type[i] == mujoco.mjtEq.mjEQ_TENDON
                assert m.eq_obj2id[i] == -1
                t = int(m.eq_obj1id[i])
                wraps = range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t])
                assert all(m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT for w in wraps)
                joints = {int(m.wrap_objid[w]) for w in wraps}
            assert {int(m.jnt_bodyid[j]) for j in joints} <= hand
        assert m.body(bh282.PALM_BODY).id in hand


@pytest.mark.parametrize("instrument", ["instrument_1", "instrument_3"])
def test_grasp_lifts_and_holds_the_instrument_with_force_closure(instrument: str) -> None:
    result = grasp(instrument)
    assert result.success, result.reason
    assert result.force_closure
    assert result.epsilon > 0.1
    assert result.mujoco_warnings == 0
    assert result.lifted_height_m == pytest.approx(0.10, abs=0.01)
    # Measured 0.16-0.17 mm / 3.6-3.9 mrad for the four instruments: the instrument turns a little
    # in the fingertip pinch under its own weight as it is lifted (its centre of mass is about
    # 31 mm from the grasp).
    assert result.slip_max_m < 0.0003
    assert result.slip_max_rad < 0.006
    held = result.phase == "hold"
    assert held.sum() == 1000
    assert np.all(result.forces[held] > 0.5)
    hand = {g.split("_")[1] for g in result.contacts.hand_geoms}
    assert hand == {"f1", "f2", "f3"}
    # Normals point into the instrument: from each contact toward the handle's axis.
    centre = result.contacts.positions.mean(axis=0)
    inward = np.einsum("ij,ij->i", result.contacts.frames[:, 0], centre - result.contacts.positions)
    assert np.all(inward > 0.0)


@pytest.mark.parametrize(
    ("instrument", "yaw_deg"), [("instrument_4", 25.0), ("instrument_2", -15.0)]
)
def test_grasp_holds_an_instrument_turned_on_the_table(instrument: str, yaw_deg: float) -> None:
    with World(instrument_name=instrument) as world:
        X = world.body_pose(instrument)
        X[:3, :3] = rot_z(np.deg2rad(yaw_deg)) @ X[:3, :3]
        X[2, 3] += 0.001  # dropped from 1 mm
        rest = world.place_instrument(instrument, X)
        # It settled turned, on the table top, and stays there through the reset of the grasp.
        assert abs(rest[2, 2]) < 5e-3  # the shaft lies (nearly) flat: 1.3 mrad, as untouched
        yaw = np.arctan2(rest[1, 2], rest[0, 2]) - np.arctan2(X[1, 2], X[0, 2])
        assert abs(yaw) < 1e-3
        plan = plan_top_down_grasp(world.tracker_pose())
        assert plan.success, plan.reason
        world.reset(plan.q[0])
        result = execute_grasp(world, plan)
    assert result.success, result.reason
    assert result.force_closure
    assert result.lifted_height_m == pytest.approx(0.10, abs=0.01)
    assert result.slip_max_m < 0.0005
    assert result.mujoco_warnings == 0


def test_a_neighbour_turned_toward_the_handle_does_not_catch_the_fingers() -> None:
    # Seed 6 of the +-3 cm / +-25 deg placements: instrument_4 lies 0.17 m from instrument_3,
    # turned 17.5 deg toward it, its handle's edge 0.09-0.11 m from the grasp axis. With the
    # fingers pre-shaped to 0.6 rad for the descent, fingers 1 and 2 came down on that handle's
    # top, took its force for their contact, and finger 3 pushed instrument_3 onto it: no force
    # closure, one contact. Pre-shaped to sim.grasp.PRESHAPE they come down beside the handle.
    poses = instrument_poses(TableSpec(jitter_xy=0.03, jitter_yaw_deg=25.0), 6)
    with World(instrument_name="instrument_3") as world:
        place_instruments(world, poses)
        neighbour = world.body_pose("instrument_4")[:3, 3]
        plan = plan_top_down_grasp(world.tracker_pose())
        assert plan.success, plan.reason
        world.reset(plan.q[0])
        result = execute_grasp(world, plan)
        moved = float(np.linalg.norm(world.body_pose("instrument_4")[:3, 3] - neighbour))
    assert result.success, result.reason
    assert result.force_closure
    assert {g.split("_")[1] for g in result.contacts.hand_geoms} == {"f1", "f2", "f3"}
    assert result.lifted_height_m == pytest.approx(0.10, abs=0.01)
    assert result.mujoco_warnings == 0
    assert moved < 1e-4


def test_closing_on_nothing_fails_with_a_reason() -> None:
    result = grasp("instrument_1", shift=(0.0, 0.15, 0.0))
    assert not result.success
    assert result.reason.startswith("no contact")
    assert result.contacts.positions.shape == (0, 3)
    assert result.epsilon == 0.0
    assert not result.force_closure


def _turn_wrist(world: World, controller: ComputedTorqueController, angle: float) -> float:
    """Turn joint 6 by ``angle`` in 4 s with the grip held; the tangential slip [m] it caused."""
    hand = world.hand_targets
    q0 = world.q
    q1 = q0.copy()
    q1[5] += angle
    move = joint_move("turn", q0, q1, joint_speed=np.full(7, 0.5), joint_acceleration=np.full(7, 1))
    X0 = palm_instrument(world, "instrument_1")
    for t in np.arange(0.0, move.duration, CONTROL_PERIOD):
        q, qd, qdd = (a[0] for a in move.sample(np.array([t])))
        assert isinstance(controller.dynamics, ArmDynamicsModel)
        controller.dynamics.set_hand_qpos(world.hand_qpos)
        world.step(controller.update(world.q, world.qd, q, qd, qdd).tau, hand)
    shift = (invert_pose(X0) @ palm_instrument(world, "instrument_1"))[:3, 3]
    return float(np.linalg.norm(shift[1:]))  # the pinch normal is the handle's x


def test_the_grip_does_not_creep_when_the_arm_turns_the_instrument() -> None:
    # MuJoCo's velocity-level friction, with the centripetal term left out of the constraint,
    # lets a held body creep outward while it is turned (see scene.GRIP_SOLREFFRICTION). The grip
    # pairs' 2 ms friction reference holds it; MuJoCo's default 20 ms, restored here on the way
    # back, lets it creep thirty times as far. Measured: 0.087 mm, then 2.8 mm.
    with World() as world:
        plan = plan_top_down_grasp(world.tracker_pose())
        world.reset(plan.q[0])
        result = execute_grasp(world, plan)
        assert result.success, result.reason
        dynamics = ArmDynamicsModel()
        dynamics.hold_instrument(np.linalg.inv(bh282.X_EH) @ result.X_palm_instrument)
        controller = ComputedTorqueController(dynamics)
        m = world.model
        assert m.npair == len(scene.INSTRUMENT_NAMES) * 2 * 11
        assert np.allclose(m.pair_solreffriction, scene.GRIP_SOLREFFRICTION)
        held = _turn_wrist(world, controller, 1.2)
        m.pair_solreffriction[:] = (0.02, 1.0)
        crept = _turn_wrist(world, controller, -1.2)
    assert held < 0.2e-3
    assert crept > 5.0 * held
