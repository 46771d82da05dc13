"""In a grasp, each finger's tactile pad reads the whole normal force on its distal link."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.control.fingers import finger_forces
from trocar.planning.grasp import plan_top_down_grasp
from trocar.robots import bh282
from trocar.sim.grasp import execute_grasp
from trocar.sim.world import World

pytestmark = pytest.mark.filterwarnings("error")


@pytest.mark.parametrize("instrument", ["instrument_1", "instrument_4"])
def test_finger_pads_read_the_summed_normal_contact_force_on_their_distal_links(
    instrument: str,
) -> None:
    with World(instrument_name=instrument) as world:
        plan = plan_top_down_grasp(world.tracker_pose())
        world.reset(plan.q[0])
        result = execute_grasp(world, plan)
        assert result.success, result.reason
        m, d = world.model, world.data
        assert d is not None
        distal = [m.body(f"bh_{f}_distal").id for f in bh282.FINGERS]
        normal = np.zeros(3)
        wrench = np.zeros(6)
        for i in range(d.ncon):
            bodies = {
                int(m.geom_bodyid[d.contact[i].geom1]),
                int(m.geom_bodyid[d.contact[i].geom2]),
            }
            for k, body in enumerate(distal):
                if body in bodies:
                    mujoco.mj_contactForce(m, d, i, wrench)
                    normal[k] += wrench[0]
        assert np.all(normal > 1.0)
        np.testing.assert_allclose(finger_forces(world.tactile()), normal, rtol=0.05)
