"""Top-down grasp and place planning: palm poses and their IK, checked with forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.errors import TrocarError
from trocar.geometry.so3 import rot_z
from trocar.kinematics import elbow_up, fk
from trocar.planning.grasp import GraspGeometry, plan_place, plan_top_down_grasp
from trocar.robots import bh282, iiwa14, scene


def palm_from_q(q: np.ndarray) -> np.ndarray:
    """Palm pose in W from the arm's forward kinematics."""
    return np.asarray(scene.X_WB) @ fk(q) @ np.asarray(bh282.X_EH)


def held_grasp() -> tuple[np.ndarray, np.ndarray]:
    """The rest pose of instrument 1 and its pose in the palm frame at the planned grasp."""
    X_WI = np.asarray(scene.X_WI[0])
    plan = plan_top_down_grasp(X_WI)
    assert plan.success, plan.reason
    return X_WI, np.linalg.inv(plan.X_WH[1]) @ X_WI


def test_grasp_configurations_reach_their_palm_poses_elbow_up_inside_the_limits() -> None:
    for X_WI in scene.X_WI:
        plan = plan_top_down_grasp(X_WI)
        assert plan.success, plan.reason
        for q, X_WH in zip(plan.q, plan.X_WH, strict=True):
            np.testing.assert_allclose(palm_from_q(q), X_WH, atol=1e-10)
            assert np.all(q > iiwa14.Q_MIN + 0.1)
            assert np.all(q < iiwa14.Q_MAX - 0.1)
            assert elbow_up(q)
        # Pregrasp and lift straight above the grasp, palm facing down.
        g = GraspGeometry()
        np.testing.assert_allclose(
            plan.X_WH[[0, 2], :3, 3] - plan.X_WH[1, :3, 3],
            [[0, 0, g.pregrasp_height], [0, 0, g.lift_height]],
            atol=1e-12,
        )
        np.testing.assert_allclose(plan.X_WH[:, :3, 2], np.tile([0.0, 0.0, -1.0], (3, 1)))


def test_place_puts_the_held_instrument_at_its_target_raised_by_the_release_height() -> None:
    X_WI, X_HI = held_grasp()
    place = plan_place(X_WI, X_HI, release_height=0.003)
    assert place.success, place.reason
    target = X_WI.copy()
    target[2, 3] += 0.003
    np.testing.assert_allclose(place.X_WI, target)
    # The instrument as held by the palm at the release configuration is at that pose.
    np.testing.assert_allclose(palm_from_q(place.q[1]) @ X_HI, target, atol=1e-10)
    g = GraspGeometry()
    rises = [p[:3, 3] - place.X_WH[1, :3, 3] for p in place.X_WH[[0, 2]]]
    np.testing.assert_allclose(rises, [[0, 0, g.lift_height], [0, 0, g.pregrasp_height]])
    for q, X_WH in zip(place.q, place.X_WH, strict=True):
        np.testing.assert_allclose(palm_from_q(q), X_WH, atol=1e-10)
        assert elbow_up(q)
    assert place.margin >= g.min_margin


def test_place_accounts_for_an_instrument_that_turned_and_shifted_in_the_hand() -> None:
    X_WI, X_HI = held_grasp()
    slipped = X_HI.copy()
    slipped[:3, :3] = rot_z(0.02) @ slipped[:3, :3]
    slipped[:3, 3] += (0.001, -0.002, 0.0015)
    place = plan_place(X_WI, slipped, release_height=0.0)
    assert place.success, place.reason
    np.testing.assert_allclose(palm_from_q(place.q[1]) @ slipped, X_WI, atol=1e-10)


def test_place_out_of_reach_fails_with_a_reason() -> None:
    X_WI, X_HI = held_grasp()
    far = X_WI.copy()
    far[:3, 3] += (3.0, 0.0, 0.0)
    place = plan_place(far, X_HI)
    assert not place.success
    assert "no elbow-up IK solution" in place.reason
    assert np.isnan(place.q).all()


def test_place_rejects_a_negative_release_height() -> None:
    X_WI, X_HI = held_grasp()
    with pytest.raises(TrocarError, match="release_height"):
        plan_place(X_WI, X_HI, release_height=-0.001)
