"""The arm-angle convention: its value at q3 = 0, the IK as its inverse, continuity, rotation."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.geometry import wrap_angle
from trocar.kinematics import (
    GLOBAL_CONFIGURATIONS,
    arm_angle,
    fk,
    ik,
    ik_configuration,
    joint_frames,
    psi_feasible,
)
from trocar.robots import iiwa14

CONFIGURATIONS = [tuple(float(v) for v in gc) for gc in GLOBAL_CONFIGURATIONS]


def configuration_q(rng: np.random.Generator, n: int, gc: tuple[float, ...]) -> np.ndarray:
    """Uniform joint positions over the joint limits with the signs gc of (q2, q4, q6)."""
    q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(n, 7))
    q[:, [1, 3, 5]] = np.abs(q[:, [1, 3, 5]]) * np.asarray(gc)
    return q


def row_of(q: np.ndarray) -> np.ndarray:
    """Index of the global configuration of each q in GLOBAL_CONFIGURATIONS."""
    return np.asarray(4 * (q[..., 1] < 0) + 2 * (q[..., 3] < 0) + (q[..., 5] < 0))


def wrist_on_elbow_side(q: np.ndarray) -> np.ndarray:
    """Whether the wrist centre lies on the elbow's side of the J1 axis (for q3 = 0)."""
    offset = iiwa14.D_SE * np.sin(q[:, 1]) + iiwa14.D_EW * np.sin(q[:, 1] - q[:, 3])
    return np.asarray(np.sign(q[:, 1]) * offset > 0.0)


def wrist_distance_from_j1(q: np.ndarray) -> np.ndarray:
    """Horizontal distance [m] of the wrist centre from the J1 axis."""
    wrist = joint_frames(q)[..., 4, :3, 3]
    return np.asarray(np.hypot(wrist[..., 0], wrist[..., 1]))


@pytest.mark.parametrize("gc", CONFIGURATIONS)
def test_arm_angle_at_q3_zero_is_0_with_wrist_on_the_elbow_side_of_j1_and_pi_otherwise(
    gc: tuple[float, ...],
) -> None:
    q = configuration_q(np.random.default_rng(31 + CONFIGURATIONS.index(gc)), 4000, gc)
    q[:, 2] = 0.0
    q = q[wrist_distance_from_j1(q) > 1e-3]
    psi = arm_angle(q)
    same = wrist_on_elbow_side(q)
    assert np.abs(psi[same]).max() <= 1e-12
    if gc[0] != gc[1]:
        # Within the joint limits an elbow bent against q2 never takes the wrist past J1.
        assert same.all()
    else:
        assert 0.1 < (~same).mean() < 0.5
        assert (np.pi - np.abs(psi[~same])).max() <= 1e-12


def test_one_pose_has_two_q3_zero_solutions_of_one_configuration_half_a_turn_apart() -> None:
    # Why psi cannot be 0 for every q with q3 = 0: the wrist of q lies past the J1 axis, and the
    # mirror image of its elbow across the shoulder-wrist line is a second q3 = 0 solution.
    q = np.array([-1.0, 0.1, 0.0, 1.5, 0.3, 0.8, 0.2])
    X = fk(q)
    mirrored = ik_configuration(X, 0.0, (1.0, 1.0, 1.0))
    np.testing.assert_allclose(ik_configuration(X, np.pi, (1.0, 1.0, 1.0)), q, atol=1e-12)
    assert abs(mirrored[2]) <= 1e-12
    assert np.array_equal(np.sign(mirrored[[1, 3, 5]]), [1.0, 1.0, 1.0])
    assert np.all((mirrored > iiwa14.Q_MIN) & (mirrored < iiwa14.Q_MAX))
    np.testing.assert_allclose(fk(mirrored), X, atol=1e-12)
    assert np.abs(wrap_angle(mirrored - q)).max() > 1.0
    assert abs(arm_angle(q)) == pytest.approx(np.pi, abs=1e-12)
    assert abs(arm_angle(mirrored)) <= 1e-12


@pytest.mark.parametrize("gc", CONFIGURATIONS)
def test_ik_at_the_arm_angle_of_q_returns_q_in_every_configuration(
    gc: tuple[float, ...],
) -> None:
    q = configuration_q(np.random.default_rng(37 + CONFIGURATIONS.index(gc)), 5000, gc)
    X = fk(q)
    psi = arm_angle(q)
    back = ik_configuration(X, psi, gc)
    assert np.abs(wrap_angle(back - q)).max() <= 1e-9
    k = int(row_of(q[0]))
    np.testing.assert_array_equal(ik(X, psi).q[:, k], back)


@pytest.mark.parametrize("gc", CONFIGURATIONS)
def test_arm_angle_is_continuous_along_joint_paths_that_keep_the_signs(
    gc: tuple[float, ...],
) -> None:
    # A straight joint segment between two q of one configuration keeps its signs. Paths that
    # take the wrist centre near the J1 axis are left out: the reference plane turns there.
    rng = np.random.default_rng(41 + CONFIGURATIONS.index(gc))
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    checked = 0
    for a, b in zip(configuration_q(rng, 40, gc), configuration_q(rng, 40, gc), strict=True):
        q = a + t * (b - a)
        if wrist_distance_from_j1(q).min() < 0.05:
            continue
        steps = np.abs(wrap_angle(np.diff(arm_angle(q))))
        assert steps.max() <= 0.05
        checked += 1
    assert checked >= 15


def test_arm_angle_turns_by_pi_where_the_wrist_centre_crosses_the_j1_axis() -> None:
    q = np.tile([-1.0, 0.0, 0.0, 1.5, 0.3, 0.8, 0.2], (401, 1))
    q[:, 1] = np.linspace(1.2, 0.1, 401)
    psi = arm_angle(q)
    same = wrist_on_elbow_side(q)
    assert same[0]
    assert not same[-1]
    assert np.count_nonzero(np.diff(same)) == 1
    assert np.abs(psi[same]).max() <= 1e-12
    assert (np.pi - np.abs(psi[~same])).max() <= 1e-12


def test_turning_the_elbow_by_delta_about_the_shoulder_wrist_line_adds_delta() -> None:
    rng = np.random.default_rng(23)
    q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(400, 7))
    delta = rng.uniform(-np.pi, np.pi, 400)
    psi = arm_angle(q)
    q_moved = ik(fk(q), psi + delta).q[np.arange(400), row_of(q)]
    frames = joint_frames(q)
    shoulder = np.array([0.0, 0.0, iiwa14.D_BS])
    u = frames[:, 4, :3, 3] - shoulder
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    e0 = frames[:, 2, :3, 3] - shoulder
    e1 = joint_frames(q_moved)[:, 2, :3, 3] - shoulder
    e0 -= (e0 * u).sum(1, keepdims=True) * u
    e1 -= (e1 * u).sum(1, keepdims=True) * u
    turned = np.arctan2((u * np.cross(e0, e1)).sum(1), (e0 * e1).sum(1))
    assert np.abs(wrap_angle(turned - delta)).max() <= 1e-9
    assert np.abs(wrap_angle(arm_angle(q_moved) - psi - delta)).max() <= 1e-9


@pytest.mark.parametrize("gc", CONFIGURATIONS)
def test_the_arm_angle_of_q_inside_the_limits_is_in_its_feasible_intervals(
    gc: tuple[float, ...],
) -> None:
    rng = np.random.default_rng(43 + CONFIGURATIONS.index(gc))
    margin = 0.02
    q = rng.uniform(iiwa14.Q_MIN + margin, iiwa14.Q_MAX - margin, size=(60, 7))
    q[:, [1, 3, 5]] = (np.abs(q[:, [1, 3, 5]]) + margin) * np.asarray(gc)
    for pose, psi in zip(fk(q), arm_angle(q), strict=True):
        intervals = psi_feasible(pose, gc)
        assert ((intervals[:, 0] <= psi) & (psi <= intervals[:, 1])).any()
