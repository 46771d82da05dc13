"""The iiwa 14 MJCF carries the constants of trocar.robots.iiwa14."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.robots import asset_path, iiwa14


def load() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(asset_path("iiwa14")))
    return model, mujoco.MjData(model)


def test_link_masses_and_centres_of_mass_at_zero_match_the_identified_values() -> None:
    model, data = load()
    mujoco.mj_kinematics(model, data)
    for i in range(7):
        body = model.body(f"iiwa_link_{i + 1}")
        assert body.mass[0] == iiwa14.LINK_MASS[i]
        np.testing.assert_allclose(data.xipos[body.id], iiwa14.LINK_COM_B[i], atol=1e-12)


def test_principal_inertias_lie_along_the_base_axes_at_zero() -> None:
    model, data = load()
    mujoco.mj_kinematics(model, data)
    for i in range(7):
        body = model.body(f"iiwa_link_{i + 1}").id
        R = data.ximat[body].reshape(3, 3)
        inertia_base = R @ np.diag(model.body_inertia[body]) @ R.T
        np.testing.assert_allclose(inertia_base, np.diag(iiwa14.LINK_INERTIA_B[i]), atol=1e-12)


def test_joint_ranges_and_torque_limits_are_the_data_sheet_values() -> None:
    model, _ = load()
    for i, name in enumerate(iiwa14.JOINT_NAMES):
        joint = model.joint(name)
        np.testing.assert_allclose(joint.range, [iiwa14.Q_MIN[i], iiwa14.Q_MAX[i]], atol=1e-15)
        motor = model.actuator(f"iiwa_motor_{i + 1}")
        assert motor.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert motor.trnid[0] == joint.id
        np.testing.assert_array_equal(motor.ctrlrange, [-iiwa14.TAU_MAX[i], iiwa14.TAU_MAX[i]])
        assert model.dof_damping[joint.dofadr[0]] > 0.0
        assert model.dof_armature[joint.dofadr[0]] > 0.0


def test_shoulder_holds_the_moment_of_the_link_weights_with_the_arm_horizontal() -> None:
    # With q2 = 90 deg the arm lies along +x; each centre of mass at height z_i above the base
    # (at q = 0) sits at lever arm z_i - d_bs from the J2 axis, so J2 must hold
    # sum_i m_i g (z_i - d_bs) for links 2..7. Gravity pushes toward larger q2 (RotY turns +x
    # toward -z), so the holding torque, MuJoCo's qfrc_bias, is negative.
    model, data = load()
    data.qpos[model.joint("iiwa_joint_2").qposadr[0]] = np.pi / 2
    mujoco.mj_forward(model, data)
    g = -model.opt.gravity[2]
    expected = -sum(
        iiwa14.LINK_MASS[i] * g * (iiwa14.LINK_COM_B[i, 2] - iiwa14.D_BS) for i in range(1, 7)
    )
    assert data.qfrc_bias[model.joint("iiwa_joint_2").dofadr[0]] == pytest.approx(
        expected, rel=1e-12
    )
