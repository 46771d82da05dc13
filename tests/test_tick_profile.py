"""The profile benchmark's timers count each part's own time, and put every function back."""

from __future__ import annotations

import time

import mujoco

from trocar.bench import tick_profile
from trocar.sim import grip_sense, loop, world


def _spin(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_timers_count_each_part_without_the_parts_it_calls() -> None:
    timers = tick_profile._Timers()
    inner = timers.wrap("inner", lambda: _spin(0.02))

    def outer_body() -> None:
        _spin(0.01)
        inner()
        inner()

    outer = timers.wrap("outer", outer_body)
    start = time.process_time()
    outer()
    total = time.process_time() - start
    assert timers.calls == {"inner": 2, "outer": 1}
    assert 0.04 <= timers.own["inner"] < 0.04 + 0.01
    assert 0.01 <= timers.own["outer"] < 0.01 + 0.01
    assert abs(timers.own["inner"] + timers.own["outer"] - total) < 1e-3


def test_instrumenting_replaces_every_part_and_restores_it() -> None:
    originals = (world.World.sense, mujoco.mj_step, loop.run_loop, grip_sense.GripSense.slip)
    timers = tick_profile._Timers()
    with tick_profile._instrumented(timers, tuple(tick_profile.PARTS)):
        assert world.World.sense is not originals[0]
        assert mujoco.mj_step is not originals[1]
        assert loop.run_loop is not originals[2]
        assert grip_sense.GripSense.slip is not originals[3]
    assert (
        world.World.sense,
        mujoco.mj_step,
        loop.run_loop,
        grip_sense.GripSense.slip,
    ) == originals
