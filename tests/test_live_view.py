"""trocar run --view: the live scene follows the world's samples at a bounded rate."""

from __future__ import annotations

import numpy as np

from replay_run import Q0, TICKS, reference
from trocar.control import ComputedTorqueController
from trocar.sim.controllers import JointTracker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import run_loop
from trocar.sim.world import World
from trocar.task.progress import ProgressMonitor
from trocar.viewer.live import UPDATE_HZ, LiveView


class WorldClock:
    """A wall clock that runs with the world's simulated time (a real-time simulation)."""

    def __init__(self, world: World) -> None:
        self.world = world

    def __call__(self) -> float:
        return self.world.time


def test_the_live_scene_updates_at_its_rate_and_shows_the_world_as_it_is() -> None:
    world = World()
    world.reset(Q0)
    live = LiveView(port=0, clock=WorldClock(world))
    try:
        live.prepare(name="short", mode="physics", rows=("home", "pivot"), fulcrum=None)
        tracker = JointTracker(reference(), ComputedTorqueController(ArmDynamicsModel()))
        run_loop(world, tracker, TICKS, monitors=[ProgressMonitor(live)])
        simulated = TICKS * 1e-3
        assert abs(live.updates - simulated * UPDATE_HZ) <= 2  # 30 per (simulated) second
        live._due = 0.0  # the next tick updates: compare the scene with the world now
        live.tick(world.sense(), None)
        shown = live.shown()  # what the server process draws, after every update sent
        assert shown["shown"] == live.updates
        data = world.data
        assert data is not None
        assert len(shown["position"]) > 20  # every body with a visible geom
        for body, position in shown["position"].items():
            np.testing.assert_allclose(position, data.xpos[body], rtol=0, atol=1e-9)
            np.testing.assert_allclose(shown["wxyz"][body], data.xquat[body], rtol=0, atol=1e-9)
        assert "live" in shown["readout"]
        assert shown["host"] == "127.0.0.1"
        assert live.url.startswith("http://127.0.0.1:")
    finally:
        live.close()
