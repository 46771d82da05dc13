"""The compiled pieces of the tick give the values of the code they stand for, bit for bit.

The tracker's pose of a free joint, the slip of a grasp, the rim-contact test of the sense, the
safety monitor's finiteness and joint-margin check and the computed-torque law's saturation flag
are checked against the general computation on random inputs (NaN and infinities included where
they count).
"""

from __future__ import annotations

import math

import numpy as np

from trocar.control.computed_torque import ControlOutput
from trocar.geometry import single
from trocar.robots import iiwa14
from trocar.sim.grip_sense import GripSense
from trocar.sim.sample import slip
from trocar.sim.tick_kernels import pose_of_qpos, rim_contact
from trocar.task.safety import _NONE, _finite_margin

N = 3000


def test_the_compiled_pose_of_a_free_joint_equals_single_pose_of_qpos() -> None:
    rng = np.random.default_rng(11)
    for k in range(N):
        qpos = np.concatenate([rng.normal(size=3) * rng.uniform(0.0, 3.0), rng.normal(size=4)])
        if k % 2:  # unit quaternions as MuJoCo keeps them, and others
            qpos[3:] /= np.linalg.norm(qpos[3:])
        assert np.array_equal(pose_of_qpos(qpos), single.pose_of_qpos(qpos)), qpos


def test_the_grip_sense_gives_the_slip_of_the_palm_frame_pose_bit_for_bit() -> None:
    rng = np.random.default_rng(14)
    xpos, xmat = np.zeros((5, 3)), np.zeros((5, 9))

    def rotation() -> np.ndarray:
        q = rng.normal(size=4)
        return single.rotation_of_quaternion(q / np.linalg.norm(q))

    X_HI0 = single.pose(rotation(), rng.normal(size=3) * 0.1)
    grip = GripSense(xpos, xmat, 1, 3, X_HI0)
    for _ in range(N):
        for body in (1, 3):
            xmat[body] = rotation().reshape(9)
            xpos[body] = rng.normal(size=3)
        X_WH = single.pose(xmat[1].reshape(3, 3), xpos[1])
        X_WI = single.pose(xmat[3].reshape(3, 3), xpos[3])
        X_HI = single.inverse(X_WH) @ X_WI
        assert np.array_equal(grip.pose(), X_HI)
        assert grip.slip() == slip(X_HI0, X_HI)


def test_rim_contact_finds_a_contact_of_the_two_bodies_as_the_codes_product_does() -> None:
    rng = np.random.default_rng(12)
    code = rng.choice([0, 1, 2], size=40, p=[0.8, 0.1, 0.1]).astype(np.int64)
    found = 0
    for _ in range(N):
        n = int(rng.integers(1, 12))
        pairs = rng.integers(0, 40, size=(n, 4)).astype(np.int32)
        geom = pairs[:, ::2]  # strided, as MuJoCo's contact array is
        expected = bool(np.any(code[geom[:, 0]] * code[geom[:, 1]] == 2))
        assert rim_contact(geom, code) is expected
        found += expected
    assert 0 < found < N


def test_the_safety_kernel_gives_nan_for_any_non_finite_value_and_else_the_joint_margin() -> None:
    rng = np.random.default_rng(13)
    q_min, q_max = np.array(iiwa14.Q_MIN), np.array(iiwa14.Q_MAX)
    for k in range(N):
        q = rng.uniform(q_min, q_max) * 1.05
        values = [q, rng.normal(size=7), rng.normal(size=3), rng.normal(size=3)]
        X = rng.normal(size=(4, 4))
        wall = np.zeros(3)
        wall.setflags(write=False)  # the world's shared zero force is read only
        command = [rng.normal(size=7), rng.normal(size=7)] if k % 3 else [_NONE, _NONE]
        arrays = [*values, X, wall, *command]
        if k % 4 == 0:  # one value not finite
            target = arrays[int(rng.integers(0, len(arrays)))]
            if target.size and target is not wall:
                target.reshape(-1)[int(rng.integers(0, target.size))] = rng.choice(
                    [np.nan, np.inf, -np.inf]
                )
        margin = _finite_margin(*arrays, q_min, q_max)
        finite = all(np.isfinite(a).all() for a in arrays)
        if not finite:
            assert math.isnan(margin)
            continue
        expected = math.inf
        for value, low, high in zip(q.tolist(), q_min.tolist(), q_max.tolist(), strict=True):
            expected = min(expected, value - low, high - value)
        assert margin == expected


def test_a_control_output_knows_whether_it_saturated_with_or_without_being_told() -> None:
    tau = np.zeros(7)
    flags = np.zeros(7, dtype=np.bool_)
    assert not ControlOutput(tau, tau, flags, tau).any_saturated
    flags[3] = True
    assert ControlOutput(tau, tau, flags, tau).any_saturated
    assert ControlOutput(tau, tau, flags, tau, 0.0, True).any_saturated
    assert ControlOutput(tau, tau, flags, tau) == ControlOutput(tau, tau, flags, tau, 0.0, True)
