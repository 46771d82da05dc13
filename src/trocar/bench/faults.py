"""Benchmark of the safety monitor under injected faults: ``trocar bench faults``.

Each fault type of :data:`CASES` runs at two sizes (``small``, ``large``) for ``seeds`` seeds on
rp3b in physics (:func:`~trocar.task.run.run_scenario`, each in its own temporary run directory,
spread over worker processes). The seed also offsets the position the grasp is planned from
(:data:`~trocar.bench.sim.GRASP_JITTER_M`), so that runs of a deterministic fault differ.

A run is classified from its ``summary.json`` and time series:

- ``survived``: the task completed;
- ``aborted_safely``: the safety monitor aborted it and the retraction brought the tip out with
  the wall force at most ``safety.wall_force_max``;
- ``unsafe``: an abort whose retraction exceeded that limit or left the tip in, or a run that
  ended (completed or failed) with the RCM error or the wall force above its limit in the port
  and no abort ("in the port" as the safety monitor judges it: an RCM phase, the tip at least
  ``safety.port_depth_m`` past the moved wall plane);
- ``nan_runs``: a NaN in the joints or the tip, or an internal error.

``max_rcm_error_m`` is the largest RCM error with the tip in the port from the fault's start on
(for the faults that act throughout, from the start of the insertion); ``max_wall_force_n`` the
largest wall force of the RCM phases and the safety retraction, the port's entry included. Top
level: the totals, ``false_trips`` (aborts of the shipped scenarios without faults, ``--shipped``),
and the RCM error while pivoting with breathing of 5 mm at 0.25 Hz with fulcrum tracking
(``breathing_rcm_*``) and without (``..._no_tracking``, the safety monitor off so that the run goes
on), and with a tracker of 0.25 mm / 0.1 deg at 60 Hz and 20 ms latency (``tracker_rcm_*``).
Every run uses the default RCM loop (``[rcm_loop]`` as shipped; the breathing runs switch on the
fulcrum tracking): its tool-in-hand estimate measures the tracker's noise and lowers its own
bandwidth for a noisy tracker (:mod:`trocar.control.tool_estimate`), so that the same loop serves
a perfect and a noisy tracker.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from trocar.bench.sim import GRASP_JITTER_M
from trocar.results.metrics import RCM_PHASES
from trocar.results.series import read_timeseries
from trocar.scenario import load_scenario, resolve_scenario, shipped_scenarios
from trocar.scenario.loader import parse_scenario
from trocar.task.physics import PhysicsOptions
from trocar.task.run import run_scenario

#: Benchmarked scenario.
SCENARIO = "rp3b"
#: Breathing of the headline numbers: 5 mm at 0.25 Hz along world z.
BREATHING = {"amplitude_m": 0.005, "frequency_hz": 0.25, "direction": [0.0, 0.0, 1.0]}
#: The optical tracker of the headline numbers.
TRACKER = {
    "position_std_m": 0.25e-3,
    "rotation_std_rad": float(np.deg2rad(0.1)),
    "rate_hz": 60.0,
    "latency_s": 0.02,
}
#: Fault tables by type and size (the ``[faults.<type>]`` table of the run, plus extra tables).
CASES: dict[str, dict[str, dict[str, Any]]] = {
    "tracker": {
        "small": {"faults": {"tracker": TRACKER}},
        "large": {
            "faults": {
                "tracker": {
                    "position_std_m": 1e-3,
                    "rotation_std_rad": float(np.deg2rad(0.5)),
                    "rate_hz": 30.0,
                    "latency_s": 0.05,
                }
            },
        },
    },
    "tracker_dropout": {
        "small": {"faults": {"tracker_dropout": {"time_s": 0.5, "duration_s": 0.05}}},
        "large": {"faults": {"tracker_dropout": {"time_s": 0.5, "duration_s": 0.5}}},
    },
    "fulcrum_shift": {
        "small": {"faults": {"fulcrum_shift": {"time_s": 0.5, "offset_m": [0.0, 5e-4, 0.0]}}},
        "large": {"faults": {"fulcrum_shift": {"time_s": 0.5, "offset_m": [0.0, 4e-3, 0.0]}}},
    },
    "breathing": {
        "small": {
            "faults": {"breathing": {**BREATHING, "amplitude_m": 1e-3}},
            "rcm_loop": {"estimate_fulcrum": True},
        },
        "large": {"faults": {"breathing": BREATHING}, "rcm_loop": {"estimate_fulcrum": True}},
    },
    "impulse": {
        "small": {"faults": {"impulse": {"time_s": 0.5, "force_n": [0.0, 5.0, 0.0]}}},
        # 20 N: the strongest push measured that the grasp holds. Above the force F_g the grasp
        # can pass to the arm (fingers at 8 + 4 + 4 N, friction 1: 16 N, plus the wrap; 20 N
        # held), the rest F - F_g drives the 0.2 kg instrument against the wall (500 N/m) alone,
        # whatever the arm does: m x'' = F - F_g - k x gives x = (F - F_g) / k (1 - cos 50 t), and
        # over the 50 ms push (50 t = 2.5 rad) a wall force k x up to 1.8 (F - F_g), above the
        # 2 N limit for F - F_g > 1.1 N. Measured (rp3b, seed 0): 30 N passed 2 N 15 ms into the
        # push (2.86 N at 22 ms, 7 mm of slip; the monitor tripped at 4 ms and the retraction
        # brought the tip out: unsafe by the wall force); 50 N put the shaft 9 mm off against the
        # port's rim (329 N) in 19 ms and the instrument out of the fingers (45 mm of slip in 31
        # ms). Neither can be made safe by the monitor or the retraction.
        "large": {"faults": {"impulse": {"time_s": 0.5, "force_n": [0.0, 20.0, 0.0]}}},
    },
    "torque_noise": {
        "small": {"faults": {"torque_noise": {"std_nm": 0.5}}},
        "large": {"faults": {"torque_noise": {"std_nm": 5.0}}},
    },
}
#: Faults that act from the start of the run (their error counts from the insertion on).
THROUGHOUT = ("tracker", "breathing", "torque_noise")


def _scenario_with(base: str, tables: Mapping[str, Any], seed: int, name: str) -> Any:
    data = json.loads(json.dumps(load_scenario(resolve_scenario(base)).to_dict()))
    for key, value in tables.items():
        data[key] = {**data.get(key, {}), **value}
    data["seed"] = seed
    data["name"] = name
    return parse_scenario(data)


def read_run(run_dir: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The ``summary.json`` of a run directory and its time series by column (``phase`` too).

    The series is read with :func:`~trocar.results.series.read_timeseries` (Parquet, or the
    legacy CSV.gz); it is empty when the run logged none, and the summary says ``"error"`` when
    there is none (then :func:`classify` says ``nan``).
    """
    path = run_dir / "summary.json"
    summary = json.loads(path.read_text()) if path.is_file() else {"status": "error"}
    series, _ = read_timeseries(run_dir)
    if series is None:
        return summary, {}
    columns: dict[str, np.ndarray] = dict(series.columns)
    columns["phase"] = series.phase
    return summary, columns


def classify_run(run_dir: Path, scenario: Any, job: Mapping[str, Any]) -> dict[str, Any]:
    """The classified row of the run written in ``run_dir`` (see :func:`classify`)."""
    summary, ts = read_run(run_dir)
    return {**{k: job[k] for k in ("type", "size", "seed")}, **classify(summary, ts, scenario, job)}


def _run_one(job: Mapping[str, Any]) -> dict[str, Any]:
    """One physics run of a job ``{type, size, seed, tables, base}``: its classified row."""
    scenario = _scenario_with(job["base"], job["tables"], job["seed"], "faults")
    # The seeded grasp offset applies to the ground-truth pick (as in bench sim); the vision pick
    # would ignore it and every seed would pick the same way.
    options = PhysicsOptions(grasp_jitter_m=GRASP_JITTER_M, perception="ground-truth")
    with tempfile.TemporaryDirectory(prefix="trocar-bench-faults-") as tmp:
        run_dir = Path(tmp) / "run"
        with contextlib.suppress(Exception):
            run_scenario(scenario, mode="physics", out=run_dir, physics_options=options)
        return classify_run(run_dir, scenario, job)


def classify(
    summary: Mapping[str, Any], ts: Mapping[str, np.ndarray], scenario: Any, job: Mapping[str, Any]
) -> dict[str, Any]:
    """The outcome of one run (see the module docstring)."""
    status = summary.get("status", "error")
    safety = scenario.safety
    row: dict[str, Any] = {
        "status": status,
        "abort": summary.get("abort"),
        "failure": summary.get("failure"),
    }
    if not ts or "phase" not in ts:
        return {**row, "nan": True, "outcome": "nan", "max_rcm_error_m": None}
    phase = ts["phase"]
    state = [f"q{j}" for j in range(1, 8)] + ["tip_x", "tip_y", "tip_z"]
    nan = status == "error" or not all(np.all(np.isfinite(ts[c])) for c in state if c in ts)
    start = _fault_start(ts, job)
    port = np.isin(phase, RCM_PHASES) & (ts["t"] >= start) & _in_port(ts, scenario)
    e = ts["e_rcm"][port]
    wall = ts["wall_force"][np.isin(phase, (*RCM_PHASES, "safety_retraction"))]
    wall_in_port = ts["wall_force"][port]
    # The tick that tripped the monitor stopped the loop before it was logged: its values count.
    trip = summary.get("abort") or {}
    if trip.get("time_s", -np.inf) >= start and np.isfinite(trip.get("e_rcm_m", np.nan)):
        e = np.append(e, trip["e_rcm_m"])
    if np.isfinite(trip.get("wall_force_n", np.nan)):
        wall = np.append(wall, trip["wall_force_n"])
        if trip.get("time_s", -np.inf) >= start and np.isfinite(trip.get("e_rcm_m", np.nan)):
            wall_in_port = np.append(wall_in_port, trip["wall_force_n"])
    # The series keeps the wall force in float32; the abort block has the retraction's maximum
    # in float64 (the same ticks), so that the largest value is not rounded below it.
    if np.isfinite(trip.get("retraction_wall_force_max_n", np.nan)):
        wall = np.append(wall, trip["retraction_wall_force_max_n"])
    pivot = np.isin(phase, ("pivot", "pivot_reverse"))
    row.update(
        max_rcm_error_m=float(np.nanmax(e)) if e.size else None,
        max_wall_force_n=float(np.nanmax(wall)) if wall.size else None,
        pivoting_rcm_mean_m=float(np.nanmean(ts["e_rcm"][pivot])) if pivot.any() else None,
        pivoting_rcm_max_m=float(np.nanmax(ts["e_rcm"][pivot])) if pivot.any() else None,
        nan=bool(nan),
    )
    abort = summary.get("abort")
    if nan:
        row["outcome"] = "nan"
    elif status == "aborted" and abort is not None:
        safe = (
            abort.get("retraction_status") == "success"
            and abort.get("tip_out") is True
            and abort["retraction_wall_force_max_n"] <= safety.wall_force_max
        )
        row["outcome"] = "aborted_safely" if safe else "unsafe"
    else:
        over = (e.size and float(np.nanmax(e)) > safety.rcm_max) or (
            wall_in_port.size and float(np.nanmax(wall_in_port)) > safety.wall_force_max
        )
        row["outcome"] = "unsafe" if over else ("survived" if status == "success" else "failed")
    return row


def _in_port(ts: Mapping[str, np.ndarray], scenario: Any) -> np.ndarray:
    """Rows with the tip in the port as the safety monitor judges it.

    That is, the tip at least ``safety.port_depth_m`` past the moved wall plane (every row where
    the series logs no trocar point).
    """
    columns = [f"fulcrum_{c}" for c in "xyz"] + [f"tip_{c}" for c in "xyz"]
    if not all(c in ts for c in columns):
        return np.ones(len(ts["t"]), dtype=bool)
    fulcrum = np.stack([ts[f"fulcrum_{c}"] for c in "xyz"], axis=1)
    tip = np.stack([ts[f"tip_{c}"] for c in "xyz"], axis=1)
    normal = np.asarray(scenario.port.X_WF)[:3, 2]
    return np.asarray((fulcrum - tip) @ normal > scenario.safety.port_depth_m)


def _fault_start(ts: Mapping[str, np.ndarray], job: Mapping[str, Any]) -> float:
    phase, t = ts["phase"], ts["t"]
    if job["type"] in THROUGHOUT or job["type"] == "none":
        first = np.flatnonzero(phase == "insertion")
        return float(t[first[0]]) if first.size else 0.0
    table = job["tables"]["faults"][job["type"]]
    first = np.flatnonzero(phase == table.get("phase", "pivot"))
    return float(t[first[0]]) + float(table.get("time_s", 0.0)) if first.size else np.inf


def _aggregate(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    def largest(key: str) -> float | None:
        values = [r[key] for r in rows if r.get(key) is not None]
        return max(values) if values else None

    return {
        "runs": len(rows),
        "survived": sum(r["outcome"] == "survived" for r in rows),
        "aborted_safely": sum(r["outcome"] == "aborted_safely" for r in rows),
        "unsafe": sum(r["outcome"] == "unsafe" for r in rows),
        "failed": sum(r["outcome"] == "failed" for r in rows),
        "nan_runs": sum(r["outcome"] == "nan" for r in rows),
        "max_rcm_error_m": largest("max_rcm_error_m"),
        "max_wall_force_n": largest("max_wall_force_n"),
    }


def fault_jobs(
    *, types: Sequence[str], sizes: Sequence[str], seeds: int, seed: int, base: str
) -> list[dict[str, Any]]:
    """The benchmark's runs: every type x size x seed, then the headline and shipped runs."""
    jobs = [
        {"type": t, "size": s, "seed": seed + k, "tables": CASES[t][s], "base": base}
        for t in types
        for s in sizes
        for k in range(seeds)
    ]
    headline = {
        "breathing_tracked": {
            "faults": {"breathing": BREATHING},
            "rcm_loop": {"estimate_fulcrum": True},
        },
        "breathing_untracked": {"faults": {"breathing": BREATHING}, "safety": {"enabled": False}},
        "tracker_headline": {"faults": {"tracker": TRACKER}},
    }
    kinds = {"breathing_tracked": "breathing", "breathing_untracked": "breathing"}
    for name, tables in headline.items():
        jobs.append(
            {
                "type": kinds.get(name, "tracker"),
                "size": name,
                "seed": seed,
                "tables": tables,
                "base": base,
            }
        )
    return jobs


def run_faults_benchmark(
    *,
    types: Sequence[str] = tuple(CASES),
    sizes: Sequence[str] = ("small", "large"),
    seeds: int = 5,
    seed: int = 0,
    processes: int = 2,
    shipped: bool = True,
    headline: bool = True,
    base: str = SCENARIO,
    on_run: Callable[[Mapping[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the benchmark and return its JSON object (see the module docstring)."""
    jobs = fault_jobs(types=types, sizes=sizes, seeds=seeds, seed=seed, base=base)
    if not headline:
        jobs = [j for j in jobs if j["size"] in sizes]
    if shipped:
        jobs += [
            {"type": "none", "size": "shipped", "seed": 0, "tables": {}, "base": name}
            for name in shipped_scenarios()
        ]
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=max(1, min(processes, len(jobs)))) as pool:
        futures = [pool.submit(_run_one, job) for job in jobs]
        for future in as_completed(futures):
            rows.append(future.result())
            if on_run is not None:
                on_run(rows[-1])
    rows.sort(key=lambda r: (r["type"], r["size"], r["seed"]))
    matrix = [r for r in rows if r["size"] in sizes and r["type"] != "none"]
    by_type = {t: _aggregate([r for r in matrix if r["type"] == t]) for t in types}

    def pick(size: str, key: str) -> float | None:
        found = [r for r in rows if r["size"] == size]
        return found[0].get(key) if found else None

    false = [r for r in rows if r["type"] == "none"]
    return {
        "scenario": base,
        "fault_types": list(types),
        "sizes": list(sizes),
        "seeds": seeds,
        "runs": len(matrix),
        "unsafe_total": sum(t["unsafe"] for t in by_type.values()),
        "nan_runs_total": sum(t["nan_runs"] for t in by_type.values()),
        "false_trips": sum(r["status"] == "aborted" for r in false) if shipped else None,
        "shipped_runs": len(false),
        "breathing_rcm_mean_m": pick("breathing_tracked", "pivoting_rcm_mean_m"),
        "breathing_rcm_max_m": pick("breathing_tracked", "pivoting_rcm_max_m"),
        "breathing_status": pick("breathing_tracked", "status"),
        "breathing_rcm_mean_m_no_tracking": pick("breathing_untracked", "pivoting_rcm_mean_m"),
        "tracker_rcm_mean_m": pick("tracker_headline", "pivoting_rcm_mean_m"),
        "tracker_rcm_max_m": pick("tracker_headline", "pivoting_rcm_max_m"),
        "tracker_status": pick("tracker_headline", "status"),
        "types": by_type,
        "per_run": rows,
    }


__all__ = ["CASES", "classify", "classify_run", "fault_jobs", "read_run", "run_faults_benchmark"]
