"""Where the time of a physics run goes: per-tick CPU time of each part of the tick loop.

:func:`run_profile` runs the physics task of a scenario (default rp3b) in this process, twice:

1. **plain**: nothing instrumented. Gives the real-time factor on one core, both from CPU time
   (``time.process_time``: simulated time over the CPU time of the tick loops, which a machine
   shared with other processes does not distort) and from wall time (the run's own figure), and
   the CPU and wall time of the whole physics run (planning between the phases included) and of
   writing the run directory.
2. **timed**: the same run with a CPU-time timer around each part (:data:`PARTS`), each counted
   exclusive of the parts it calls (a stack of timers, like a profiler that sees only these
   functions). ``tick_loop`` is what the loop itself costs beyond them (its Python overhead and
   the logging of every tick); ``outside_loops`` is the rest of the physics run (planning,
   sampling the trajectories, the grasp check). The timers cost about ``timer_overhead_us``
   per timed call in isolation (more on a loaded machine); it is measured and reported, not
   subtracted, and ``timed_run_cpu_ratio`` says how much slower the timed run was.

Optionally (``cprofile > 0``) a third run under :mod:`cProfile` with a CPU-time clock lists the
functions with the most own time (cProfile's per-call cost inflates small functions: the
targeted timers are the reference).

Both physics runs must give the same time series (the timers change nothing but the clock): the
result says whether they did (``timed_run_identical``), with the run's accuracy figures (RCM error
while pivoting, MuJoCo warnings).
"""

from __future__ import annotations

import cProfile
import importlib
import pstats
import resource
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

import numpy as np

from trocar.bench.ik import machine_info
from trocar.kinematics import warm_up
from trocar.scenario import Scenario, load_scenario, resolve_scenario
from trocar.sim import SceneModel
from trocar.task.context import PhysicsOptions
from trocar.task.physics import run_physics
from trocar.task.record import RunRecord
from trocar.task.run import true_fulcrum
from trocar.task.writer import write_run

#: The timed parts: name -> (module, attribute path of the function or method). MuJoCo's own step
#: (contacts and constraint solver included) is ``mj_step1`` (its position and velocity stage,
#: run by ``World.sense``) plus ``mj_step2`` (the rest and the integration, run by
#: ``World.step``); ``mj_step`` is a whole step where there was no sense before it.
PARTS: dict[str, tuple[str, str]] = {
    "tick_loop": ("trocar.sim.loop", "run_loop"),
    "world_sense": ("trocar.sim.world", "World.sense"),
    "wall_model": ("trocar.sim.wall", "AbdominalWall.apply_force"),
    "contact_force": ("trocar.sim.world", "World.contact_force"),
    "tracker": ("trocar.sim.world", "World.tracker_pose"),
    "slip": ("trocar.sim.grip_sense", "GripSense.slip"),
    "touch_cells": ("trocar.sim.world", "World._touch_cells"),
    "world_step": ("trocar.sim.world", "World.step"),
    "mj_step": ("mujoco", "mj_step"),
    "mj_step1": ("mujoco", "mj_step1"),
    "mj_step2": ("mujoco", "mj_step2"),
    "controller": ("trocar.sim.controllers", "JointTracker.command"),
    "rcm_loop": ("trocar.control.rcm_loop", "RcmLoop.step"),
    "finger_control": ("trocar.sim.grasp", "_FingerLoop.__call__"),
    "computed_torque": ("trocar.control.computed_torque", "ComputedTorqueController.update"),
    "dynamics_model": ("trocar.sim.dynamics_model", "ArmDynamicsModel.inverse_dynamics"),
    "dynamics_bias": ("trocar.sim.dynamics_model", "ArmDynamicsModel.bias"),
    "dynamics_hand": ("trocar.sim.dynamics_model", "ArmDynamicsModel.set_hand_qpos"),
    "monitors": ("trocar.task.motion", "LostInstrument.check"),
    "safety_monitor": ("trocar.task.safety", "SafetyMonitor.check"),
    "monitor_settled": ("trocar.sim.grasp", "_Settled.check"),
}


class _Timers:
    """Exclusive CPU time per named part, kept with a stack of running timers."""

    def __init__(self) -> None:
        self.own: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[list[float]] = []

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        clock, stack, own, calls = time.process_time, self._stack, self.own, self.calls

        def timed(*args: Any, **kwargs: Any) -> Any:
            children = [0.0]
            stack.append(children)
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = clock() - start
                stack.pop()
                own[name] += spent - children[0]
                calls[name] += 1
                if stack:
                    stack[-1][0] += spent

        return timed


def _resolve(module: str, path: str) -> tuple[object, str]:
    owner: object = importlib.import_module(module)
    *parents, attribute = path.split(".")
    for part in parents:
        owner = getattr(owner, part)
    return owner, attribute


@contextmanager
def _instrumented(timers: _Timers, parts: tuple[str, ...]) -> Iterator[None]:
    """Replace each of ``parts`` (:data:`PARTS`) by its timed wrapper, wherever it was imported."""
    undo: list[tuple[object, str, object]] = []
    try:
        for name in parts:
            module, path = PARTS[name]
            owner, attribute = _resolve(module, path)
            original = getattr(owner, attribute)
            wrapped = timers.wrap(name, original)
            undo.append((owner, attribute, original))
            setattr(owner, attribute, wrapped)
            if "." in path:
                continue
            # A module-level function is also bound by name in the modules that imported it.
            for key, other in list(sys.modules.items()):
                if not key.startswith(("trocar.", "mujoco")) or other is owner:
                    continue
                if getattr(other, attribute, None) is original:
                    undo.append((other, attribute, original))
                    setattr(other, attribute, wrapped)
        yield
    finally:
        for owner, attribute, original in reversed(undo):
            setattr(owner, attribute, original)


def _children_cpu_s() -> float:
    """CPU time of the finished child processes (the report's figure helper) [s]."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timer_overhead_s() -> float:
    """CPU time one timed call of an empty function costs [s] (median of 5 x 20000 calls)."""
    timers = _Timers()
    empty = timers.wrap("empty", lambda: None)
    rounds = []
    for _ in range(5):
        start = time.process_time()
        for _ in range(20_000):
            empty()
        rounds.append((time.process_time() - start) / 20_000)
    return float(np.median(rounds))


def _physics(
    scenario: Scenario, fulcrum: np.ndarray, parts: tuple[str, ...], options: PhysicsOptions
) -> tuple[RunRecord, float, _Timers]:
    """A physics run with ``parts`` timed: its record, CPU time [s] and timers."""
    timers = _Timers()
    with _instrumented(timers, parts):
        cpu = time.process_time()
        record = run_physics(scenario, options=options, fulcrum=fulcrum)
        cpu = time.process_time() - cpu
    return record, cpu, timers


def _identical(a: RunRecord, b: RunRecord) -> bool:
    if a.log.n != b.log.n or set(a.log.arrays) != set(b.log.arrays):
        return False
    return all(_same(np.asarray(a.log[k]), np.asarray(b.log[k])) for k in a.log.arrays)


def _same(x: np.ndarray, y: np.ndarray) -> bool:
    """Equal arrays, NaN equal to NaN."""
    return bool(np.array_equal(x, y, equal_nan=x.dtype.kind == "f"))


def run_profile(
    scenario: str = "rp3b",
    *,
    cprofile: int = 0,
    perception: Literal["vision", "ground-truth"] = "vision",
) -> dict[str, Any]:
    """Profile the physics run of ``scenario`` (see the module docstring).

    Args:
        scenario: A scenario file or shipped name.
        cprofile: Functions to list from a third run under cProfile (0: no such run).
        perception: How the pick finds the instrument (``PhysicsOptions.perception``).

    Returns:
        A JSON-serialisable dict: ``real_time_factor`` (CPU) and ``real_time_factor_wall``,
        ``ticks``, ``cpu_us_per_tick``, ``parts_us_per_tick`` (part -> exclusive CPU time per
        tick [us], largest first), ``parts_calls``, ``physics_cpu_s`` and ``physics_wall_s`` (the
        whole physics run), ``write_cpu_s`` (with the figure helper's) and ``write_wall_s``
        (writing its run directory),
        ``pivot_rcm_mean_m``, ``pivot_rcm_max_m``, ``mujoco_warnings``, ``timed_run_identical``,
        ``timer_overhead_us``, ``cprofile_top`` (with ``cprofile``) and ``machine``.
    """
    spec = load_scenario(resolve_scenario(scenario))
    options = PhysicsOptions(perception=perception)
    warm_up()
    fulcrum = true_fulcrum(SceneModel(), spec)
    wall = time.perf_counter()
    plain, plain_cpu, outer = _physics(spec, fulcrum, ("tick_loop",), options)
    plain_wall = time.perf_counter() - wall
    loop_cpu = outer.own["tick_loop"]
    with tempfile.TemporaryDirectory(prefix="trocar-bench-profile-") as tmp:
        run_dir = Path(tmp)
        (run_dir / "scenario.toml").write_text(spec.to_toml())
        cpu, wall = time.process_time() + _children_cpu_s(), time.perf_counter()
        summary = write_run(run_dir, plain, {"scenario": spec.name, "mode": "physics"})
        write_cpu = time.process_time() + _children_cpu_s() - cpu
        write_wall = time.perf_counter() - wall
    timed, timed_cpu, timers = _physics(spec, fulcrum, tuple(PARTS), options)
    ticks = plain.log.n
    loops = sum(timers.own[name] for name in PARTS)
    parts = {name: timers.own[name] for name in PARTS}
    parts["outside_loops"] = timed_cpu - loops
    per_tick = {
        name: 1e6 * value / max(ticks, 1)
        for name, value in sorted(parts.items(), key=lambda kv: -kv[1])
    }
    simulated = float(plain.facts.get("simulated_time_s", 0.0))
    pivot = summary.get("rcm", {}).get("pivoting", {})
    result: dict[str, Any] = {
        "scenario": spec.name,
        "perception": perception,
        "status": plain.status,
        "ticks": ticks,
        "simulated_time_s": simulated,
        "real_time_factor": simulated / loop_cpu if loop_cpu > 0.0 else None,
        "real_time_factor_note": "simulated time over the CPU time (time.process_time) of "
        "every tick loop of the plain run, one process on one core; planning between the "
        "phases not included",
        "real_time_factor_wall": plain.facts.get("real_time_factor"),
        "cpu_us_per_tick": 1e6 * loop_cpu / max(ticks, 1),
        "parts_us_per_tick": per_tick,
        "parts_calls": {name: timers.calls[name] for name in PARTS},
        "parts_note": "exclusive CPU time per tick of the timed run (the timers make it "
        "timed_run_cpu_ratio times slower than the plain run, most in the parts with the most "
        "calls); tick_loop: the loop's own Python and logging; outside_loops: planning and setup "
        "between the loops",
        "physics_cpu_s": plain_cpu,
        "physics_wall_s": plain_wall,
        "timed_physics_cpu_s": timed_cpu,
        "timed_run_cpu_ratio": timed_cpu / plain_cpu if plain_cpu > 0.0 else None,
        "write_cpu_s": write_cpu,
        "write_wall_s": write_wall,
        "pivot_rcm_mean_m": pivot.get("mean_m"),
        "pivot_rcm_max_m": pivot.get("max_m"),
        "mujoco_warnings": summary.get("mujoco_warnings"),
        "timed_run_identical": _identical(plain, timed),
        "timer_overhead_us": 1e6 * _timer_overhead_s(),
        "machine": machine_info(),
    }
    if cprofile > 0:
        result["cprofile_top"] = _cprofile(spec, fulcrum, cprofile, options)
    return result


def _cprofile(
    spec: Scenario, fulcrum: np.ndarray, top: int, options: PhysicsOptions
) -> list[dict[str, Any]]:
    """The ``top`` functions by own CPU time in a run under cProfile."""
    profiler = cProfile.Profile(time.process_time)
    profiler.enable()
    run_physics(spec, options=options, fulcrum=fulcrum)
    profiler.disable()
    stats = pstats.Stats(profiler)
    rows: list[dict[str, Any]] = []
    table: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    for (file, line, name), (_, calls, own, cumulative, _) in table.items():
        rows.append(
            {
                "function": f"{Path(file).name}:{line}({name})",
                "calls": int(calls),
                "own_s": float(own),
                "cumulative_s": float(cumulative),
            }
        )
    rows.sort(key=lambda row: -row["own_s"])
    return rows[:top]


__all__ = ["PARTS", "run_profile"]
