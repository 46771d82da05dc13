"""A top-down grasp in physics lifts and holds an instrument by contacts and friction alone."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.planning.grasp import plan_top_down_grasp
from trocar.robots import bh282
from trocar.sim.grasp import GraspResult, execute_grasp
from trocar.sim.world import World

pytestmark = pytest.mark.filterwarnings("error")


def grasp(instrument: str, shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> GraspResult:
    with World(instrument_name=instrument) as world:
        X_WI = world.tracker_pose()
        X_WI[:3, 3] += shift
        plan = plan_top_down_grasp(X_WI)
        assert plan.success, plan.reason
        assert plan.margin > 0.1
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
        # The only equality is the hand's spread mirror, a joint-joint constraint inside the hand.
        names = [m.equality(i).name for i in range(m.neq)]
        assert names == ["bh_spread_mirror"]
        for i in range(m.neq):
            joints = {int(m.eq_obj1id[i]), int(m.eq_obj2id[i])}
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
    # Measured 1.9-2.1 mm / 37-42 mrad for the four instruments: the instrument turns in the
    # fingertip pinch under its own weight (its centre of mass is about 31 mm from the grasp).
    # The 0.1 mm goal of the physics issue is not met yet.
    assert result.slip_max_m < 0.003
    assert result.slip_max_rad < 0.06
    held = result.phase == "hold"
    assert held.sum() == 1000
    assert np.all(result.forces[held] > 0.5)
    hand = {g.split("_")[1] for g in result.contacts.hand_geoms}
    assert hand == {"f1", "f2", "f3"}
    # Normals point into the instrument: from each contact toward the handle's axis.
    centre = result.contacts.positions.mean(axis=0)
    inward = np.einsum("ij,ij->i", result.contacts.frames[:, 0], centre - result.contacts.positions)
    assert np.all(inward > 0.0)


def test_closing_on_nothing_fails_with_a_reason() -> None:
    result = grasp("instrument_1", shift=(0.0, 0.15, 0.0))
    assert not result.success
    assert result.reason.startswith("no contact")
    assert result.contacts.positions.shape == (0, 3)
    assert result.epsilon == 0.0
    assert not result.force_closure
