"""Benchmark of the physics run: seeded rp3b runs with the RCM loop on and off.

Each run is :func:`~trocar.task.physics.run_physics` on ``scenarios/rp3b.toml`` with the scenario's
seed replaced by ``k`` (``seed .. seed + runs - 1``), in its own temporary run directory, the runs
spread over ``processes`` worker processes (:class:`concurrent.futures.ProcessPoolExecutor`).

What the seed changes: the physics world is deterministic and the tracker has no noise by
default, so without more the runs would be bit-identical. The benchmark therefore sets
:attr:`~trocar.task.physics.PhysicsOptions.grasp_jitter_m` (:data:`GRASP_JITTER_M`): the position
the grasp is planned from gets a seeded horizontal offset (a perception error of a few mm), so each
seed grasps the handle at a slightly different place, and the tool-in-hand transform, the creep of
the instrument in the hand and the RCM errors differ from run to run.

RCM statistics are pooled over the runs from each run's per-group mean, population standard
deviation and sample count (:func:`pool_statistics`), exactly as if computed on all samples at
once; maxima are the maxima over runs. Only runs that held the instrument through both pivots
count (success, or a failure from the retraction on): a run that lost it goes on logging a shaft
far from the trocar. Per-run timings (real-time factor, controller tick) are
medians over runs: each run is one process on one core.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from trocar.bench.ik import machine_info
from trocar.results.metrics import PAPER_TABLE_I
from trocar.scenario import load_scenario, resolve_scenario
from trocar.task.physics import PhysicsOptions
from trocar.task.run import run_scenario

#: The benchmarked scenario (shipped name).
SCENARIO = "rp3b"
#: Standard deviation of the seeded grasp offset per horizontal axis [m] (see module docstring).
GRASP_JITTER_M = 0.002
#: The goal numbers of the benchmark (10 seeded runs).
GOALS: dict[str, Any] = {
    "pivot_rcm_mean_m_max": 1e-6,
    "pivot_rcm_max_m_max": 5e-6,
    "still_rcm_mean_m_max": 0.3e-6,
    "max_slip_m_max": 1e-4,
    "grasp_success_rate_min": 1.0,
    "mujoco_warnings_max": 0,
    "real_time_factor_min": 2.0,
    "controller_tick_p99_s_max": 1e-3,
}


def pool_statistics(groups: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Pool ``{"mean_m", "std_m", "max_m", "n"}`` statistics of disjoint sample sets.

    With ``N = sum n_i``, the pooled mean is ``sum n_i m_i / N`` and the pooled (population)
    variance ``sum n_i (s_i^2 + (m_i - m)^2) / N``, the mean and ``numpy.std`` of the
    concatenated samples; the maximum is the largest ``max_m``. Groups with ``n = 0`` (or a
    ``None`` mean) are left out; with none left every value is None and ``n`` is 0.
    """
    kept = [g for g in groups if int(g.get("n") or 0) > 0 and g.get("mean_m") is not None]
    if not kept:
        return {"mean_m": None, "std_m": None, "max_m": None, "n": 0}
    n = np.array([int(g["n"]) for g in kept], dtype=np.float64)
    mean = np.array([float(g["mean_m"]) for g in kept])
    std = np.array([float(g["std_m"]) for g in kept])
    total = float(n.sum())
    pooled = float((n * mean).sum() / total)
    variance = float((n * (std**2 + (mean - pooled) ** 2)).sum() / total)
    return {
        "mean_m": pooled,
        "std_m": float(np.sqrt(max(variance, 0.0))),
        "max_m": float(max(float(g["max_m"]) for g in kept)),
        "n": int(total),
    }


def _run_one(seed: int, rcm_loop: bool) -> dict[str, Any]:
    """One physics run of :data:`SCENARIO` with ``seed`` in a temporary run directory.

    Returns the figures the benchmark needs (the run directory is deleted). An exception inside
    the run is returned as ``status = "error"`` with its reason.
    """
    scenario = replace(load_scenario(resolve_scenario(SCENARIO)), seed=seed)
    options = PhysicsOptions(
        rcm_loop=rcm_loop, grasp_jitter_m=GRASP_JITTER_M, perception="ground-truth"
    )
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"trocar-bench-sim-{seed}-") as tmp:
        run_dir = Path(tmp) / "run"
        # One bad seed must not end the benchmark: run_scenario writes status "error" and the
        # reason into summary.json before it raises.
        with contextlib.suppress(Exception):
            run_scenario(scenario, mode="physics", out=run_dir, physics_options=options)
        summary = json.loads((run_dir / "summary.json").read_text())
    rcm = summary.get("rcm", {})
    grasp = summary.get("grasp", {})
    place = summary.get("place", {})
    per_phase = grasp.get("slip_max_m_per_phase", {})
    carried = [v for name, v in per_phase.items() if name not in ("place", "home")]
    return {
        "seed": seed,
        "rcm_loop": rcm_loop,
        "status": summary["status"],
        "failure": summary.get("failure"),
        "grasp_success": bool(grasp.get("success", False)),
        "grasp_epsilon": grasp.get("epsilon"),
        "grasp_jitter_offset_m": summary.get("grasp_jitter_offset_m"),
        "slip_max_m": grasp.get("slip_max_m"),
        "slip_max_m_to_retraction": max(carried) if carried else None,
        "slip_in_port_range_m": grasp.get("slip_in_port_range_m"),
        "place_success": bool(place.get("success", False)),
        "place_error_m": place.get("position_error_m"),
        "pivoting": rcm.get("pivoting", {"n": 0}),
        "still": rcm.get("still", {"n": 0}),
        "wall_force_max_n": summary.get("wall_force_max_n"),
        "mujoco_warnings": summary.get("mujoco_warnings"),
        "real_time_factor": summary.get("real_time_factor"),
        "simulated_time_s": summary.get("simulated_time_s"),
        "controller_tick_p50_s": summary.get("controller_tick_p50_s"),
        "controller_tick_p99_s": summary.get("controller_tick_p99_s"),
        "saturated_ticks": summary.get("saturated_ticks"),
        "process_wall_s": time.perf_counter() - start,
    }


#: Failure phases after which a run's pivoting statistics still describe a held instrument.
_AFTER_PIVOTING = ("retraction", "writing", "place", "home")


def _held_through_pivoting(row: Mapping[str, Any]) -> bool:
    """Whether the run succeeded or failed only after both pivots (its pivot figures count)."""
    if row["status"] == "success":
        return True
    return str((row["failure"] or {}).get("phase")) in _AFTER_PIVOTING


def _values(runs: Sequence[Mapping[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in runs if r.get(key) is not None]


def _median(runs: Sequence[Mapping[str, Any]], key: str) -> float | None:
    values = _values(runs, key)
    return float(np.median(values)) if values else None


def _largest(runs: Sequence[Mapping[str, Any]], key: str) -> float | None:
    values = _values(runs, key)
    return max(values) if values else None


def _failures(runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    return [
        {"seed": r["seed"], "status": r["status"], **(r["failure"] or {})}
        for r in runs
        if r["status"] != "success"
    ]


def _goal_check(result: Mapping[str, Any]) -> dict[str, bool | None]:
    def le(key: str, goal: str) -> bool | None:
        value = result.get(key)
        return None if value is None else bool(value <= GOALS[goal])

    def ge(key: str, goal: str) -> bool | None:
        value = result.get(key)
        return None if value is None else bool(value >= GOALS[goal])

    return {
        "pivot_rcm_mean_m": le("pivot_rcm_mean_m", "pivot_rcm_mean_m_max"),
        "pivot_rcm_max_m": le("pivot_rcm_max_m", "pivot_rcm_max_m_max"),
        "still_rcm_mean_m": le("still_rcm_mean_m", "still_rcm_mean_m_max"),
        "max_slip_m": le("max_slip_m", "max_slip_m_max"),
        "grasp_success_rate": ge("grasp_success_rate", "grasp_success_rate_min"),
        "mujoco_warnings": le("mujoco_warnings", "mujoco_warnings_max"),
        "real_time_factor": ge("real_time_factor", "real_time_factor_min"),
        "controller_tick_p99_s": le("controller_tick_p99_s", "controller_tick_p99_s_max"),
    }


def run_sim_benchmark(
    *,
    runs: int = 10,
    processes: int = 2,
    seed: int = 0,
    loop_off: bool = True,
    on_run: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the benchmark (see the module docstring) and return a JSON-serialisable dict.

    Args:
        runs: Seeded runs with the RCM loop on (and as many with it off).
        processes: Worker processes.
        seed: First seed; the runs use ``seed .. seed + runs - 1``.
        loop_off: Also run the same seeds with the RCM loop off (``*_loop_off`` keys; None
            without them).
        on_run: Told each run's row as it finishes (in the order they finish).

    Returns:
        Pooled figures (``pivot_rcm_*``, ``still_rcm_*``), rates, worst values, medians of the
        per-run timings, the loop-off figures (None with ``loop_off_reason`` when no loop-off
        run reached the pivot), ``per_run`` rows, ``paper`` (Table I), ``goals`` with
        ``goals_met``, and ``machine``.
    """
    if runs < 1 or processes < 1:
        raise ValueError(f"runs and processes must be >= 1, got {runs} and {processes}")
    seeds = list(range(seed, seed + runs))
    jobs = [(k, True) for k in seeds] + ([(k, False) for k in seeds] if loop_off else [])
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=min(processes, len(jobs))) as pool:
        futures = {pool.submit(_run_one, k, loop): i for i, (k, loop) in enumerate(jobs)}
        done: dict[int, dict[str, Any]] = {}
        for future in as_completed(futures):
            done[futures[future]] = future.result()
            if on_run is not None:
                on_run(done[futures[future]])
        rows = [done[i] for i in range(len(jobs))]
    wall_s = time.perf_counter() - start
    on = [r for r in rows if r["rcm_loop"]]
    off = [r for r in rows if not r["rcm_loop"]]
    pivot = pool_statistics(r["pivoting"] for r in on if _held_through_pivoting(r))
    still_stats = pool_statistics(r["still"] for r in on if _held_through_pivoting(r))
    warnings = _values(on, "mujoco_warnings")
    result: dict[str, Any] = {
        "scenario": SCENARIO,
        "runs": runs,
        "seeds": seeds,
        "processes": processes,
        "grasp_jitter_m": GRASP_JITTER_M,
        "grasp_success_rate": sum(r["grasp_success"] for r in on) / runs,
        "success_rate": sum(r["status"] == "success" for r in on) / runs,
        "pivot_rcm_mean_m": pivot["mean_m"],
        "pivot_rcm_std_m": pivot["std_m"],
        "pivot_rcm_max_m": pivot["max_m"],
        "pivot_n": pivot["n"],
        "still_rcm_mean_m": still_stats["mean_m"],
        "still_rcm_std_m": still_stats["std_m"],
        "still_rcm_max_m": still_stats["max_m"],
        "still_n": still_stats["n"],
        "max_slip_m": _largest(on, "slip_max_m"),
        "max_slip_m_note": "largest slip of any run from the end of closing to the release "
        "(max_slip_m_to_retraction: up to the end of the retraction)",
        "max_slip_m_to_retraction": _largest(on, "slip_max_m_to_retraction"),
        "max_slip_in_port_range_m": _largest(on, "slip_in_port_range_m"),
        "place_success_rate": sum(r["place_success"] for r in on) / runs,
        "max_place_error_m": _largest(on, "place_error_m"),
        "max_wall_force_n": _largest(on, "wall_force_max_n"),
        "mujoco_warnings": int(sum(warnings)),
        "real_time_factor": _median(on, "real_time_factor"),
        "real_time_factor_note": "median over runs of simulated / wall time of every tick of the "
        "run (from the first move of the pick to home) in one process (planning between the "
        "phases not included)",
        "controller_tick_p50_s": _median(on, "controller_tick_p50_s"),
        "controller_tick_p99_s": _median(on, "controller_tick_p99_s"),
        "controller_tick_p99_s_worst": _largest(on, "controller_tick_p99_s"),
        "failures": _failures(on),
        "pooled_runs": sum(_held_through_pivoting(r) for r in on),
        "pivot_rcm_mean_m_loop_off": None,
        "pivot_rcm_max_m_loop_off": None,
        "wall_time_s": wall_s,
    }
    if loop_off:
        off_pivot = pool_statistics(r["pivoting"] for r in off if _held_through_pivoting(r))
        logged = pool_statistics(r["pivoting"] for r in off if not _held_through_pivoting(r))
        result.update(
            pivot_rcm_mean_m_loop_off=off_pivot["mean_m"],
            pivot_rcm_std_m_loop_off=off_pivot["std_m"],
            pivot_rcm_max_m_loop_off=off_pivot["max_m"],
            pivot_n_loop_off=off_pivot["n"],
            success_rate_loop_off=sum(r["status"] == "success" for r in off) / runs,
            failures_loop_off=_failures(off),
        )
        if off_pivot["n"] == 0:
            reasons = sorted({f"{f.get('phase')}: {f.get('reason')}" for f in _failures(off)})
            result["loop_off_reason"] = (
                "no run with the RCM loop off held the instrument through the pivot: "
                + "; ".join(reasons)
            )
        if logged["n"]:
            # What was logged in the pivots of runs that had already lost the instrument (the
            # arm goes on with the plan): the shaft far from the trocar, not an RCM figure.
            result["pivot_rcm_mean_m_loop_off_logged_after_failure"] = logged["mean_m"]
            result["pivot_rcm_max_m_loop_off_logged_after_failure"] = logged["max_m"]
    else:
        result["loop_off_reason"] = "not run (loop_off=False)"
    result.update(
        per_run=rows,
        paper=dict(PAPER_TABLE_I),
        goals=GOALS,
        goals_met=_goal_check(result),
        machine=machine_info() | {"processes_used": min(processes, len(jobs))},
    )
    return result


__all__ = ["GOALS", "GRASP_JITTER_M", "pool_statistics", "run_sim_benchmark"]
