"""The touch cells evaluated on demand equal MuJoCo's sensors evaluated in every step, bit for bit.

The world disables MuJoCo's sensor stage and runs it (``mj_sensorAcc``) only when a sense or
``World.tactile`` reads the cells. Here a second world keeps the sensor stage of every step, so
that ``sensordata`` holds the values MuJoCo computed inside the last step; every time the cells
are read on demand they are compared with those. A grasp makes the cells non-zero; the world
without the sensor stage runs the same grasp to the same state bits (sensors do not act).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from trocar.planning.grasp import plan_top_down_grasp
from trocar.robots import bh282
from trocar.sim.grasp import execute_grasp
from trocar.sim.world import World

pytestmark = pytest.mark.filterwarnings("error")


def _grasp(world: World) -> None:
    plan = plan_top_down_grasp(world.tracker_pose())
    world.reset(plan.q[0])
    result = execute_grasp(world, plan)
    assert result.success, result.reason


def test_touch_cells_on_demand_equal_the_sensors_of_every_step() -> None:
    compared: list[np.ndarray] = []
    with World(sense_tactile=False) as stepped:
        stepped.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        cells = np.array([stepped.model.sensor(n).adr[0] for n in bh282.TACTILE_SENSORS])
        on_demand: Callable[[mujoco.MjData], np.ndarray] = stepped._touch_cells

        def checked(d: mujoco.MjData) -> np.ndarray:
            in_step = np.array(d.sensordata[cells])  # what the last step's sensor stage gave
            now = on_demand(d)
            assert np.array_equal(now, in_step)
            compared.append(now)
            return now

        stepped._touch_cells = checked  # type: ignore[method-assign]
        _grasp(stepped)
        assert not stepped.sense_tactile  # the grasp asked for the cells, then gave them back
        stepped.tactile()  # after a step: the step's cells (compared in checked)
        state = np.array(stepped.data.qpos), np.array(stepped.data.qvel)
    touched = np.array(compared)
    assert touched.shape[0] > 1000
    assert touched.max() > 1.0
    with World(sense_tactile=False) as world:
        _grasp(world)
        assert world.data is not None
        assert np.array_equal(world.data.qpos, state[0])
        assert np.array_equal(world.data.qvel, state[1])


def test_a_sense_without_touch_cells_gives_nan_and_tactile_still_reads_them() -> None:
    with World(sense_tactile=False) as world:
        world.reset(np.zeros(7))
        world.step(np.zeros(7))
        sample = world.sense()
        assert sample.tactile.shape == (96,)
        assert np.isnan(sample.tactile).all()
        # Between a sense and its step: the current contacts' cells (a resting hand: zero).
        assert np.array_equal(world.tactile(), np.zeros(96))
        world.sense_tactile = True
        assert np.array_equal(world.sense().tactile, np.zeros(96))
