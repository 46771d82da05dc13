"""The scene's hand, closed around nothing by the finger force controller's references."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.control.fingers import FingerForceControl, finger_forces
from trocar.robots import asset_path, bh282

# An arm configuration with the hand well above the table and the instruments.
Q_ARM = np.array([0.0, -0.3, 0.0, 1.2, 0.0, -0.6, 0.0])


def close_empty_hand(flex: float, spread: float, seconds: float = 1.5) -> tuple[np.ndarray, ...]:
    model = mujoco.MjModel.from_xml_path(str(asset_path("scene")))
    data = mujoco.MjData(model)
    arm = [model.joint(f"iiwa_joint_{i}") for i in range(1, 8)]
    qadr = np.array([j.qposadr[0] for j in arm])
    vadr = np.array([j.dofadr[0] for j in arm])
    hand = [model.actuator(name).id for name in bh282.ACTUATOR_NAMES]
    data.qpos[qadr] = Q_ARM
    mujoco.mj_forward(model, data)
    control = FingerForceControl()
    state = control.initial_state(spread=spread, flex=[flex, flex, flex])
    # Zero target force: the loop holds its references, which the servos then track.
    out = control.step(state, force=[0.0, 0.0, 0.0], reference=[0.0, 0.0, 0.0])
    tactile = np.array([data.sensor(name).data[0] for name in bh282.TACTILE_SENSORS])
    for _ in range(int(seconds / model.opt.timestep)):
        data.ctrl[hand] = out.ctrl
        data.qpos[qadr] = Q_ARM  # the arm is held kinematically
        data.qvel[vadr] = 0.0
        mujoco.mj_step(model, data)
        tactile = np.array([data.sensor(name).data[0] for name in bh282.TACTILE_SENSORS])

    def q(name: str) -> float:
        return float(data.qpos[model.joint(name).qposadr[0]])

    prox = np.array([q(n) for n in bh282.PROXIMAL_JOINTS])
    dist = np.array([q(n) for n in bh282.DISTAL_JOINTS])
    spreads = np.array([q(n) for n in bh282.SPREAD_JOINTS])
    return prox, dist, spreads, finger_forces(tactile)


# Flex angles where the empty fingers do not touch each other (at 2 rad fingers 1 and 2 collide).
@pytest.mark.parametrize(("flex", "spread"), [(1.0, 0.4), (0.3, 0.0), (1.4, 1.2)])
def test_empty_hand_closes_to_the_references_with_distal_a_third_of_proximal(
    flex: float, spread: float
) -> None:
    prox, dist, spreads, forces = close_empty_hand(flex=flex, spread=spread)
    # Gravity on the links against the servo and coupling-spring stiffness leaves a few mrad.
    np.testing.assert_allclose(prox, flex, atol=0.005)
    np.testing.assert_allclose(dist, prox / 3.0, atol=0.005)
    np.testing.assert_allclose(spreads, [spread, -spread], atol=0.002)
    np.testing.assert_array_equal(forces, 0.0)
