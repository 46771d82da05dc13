"""`trocar bench sim`: pooling of RCM statistics over runs, and one real physics run (~40 s)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from trocar.bench.sim import GOALS, pool_statistics, run_sim_benchmark
from trocar.results.metrics import PAPER_TABLE_I, statistics


def test_pooling_equals_numpy_on_concatenated_samples() -> None:
    rng = np.random.default_rng(3)
    chunks = [rng.gamma(2.0, 1e-6 * (k + 1), size=int(rng.integers(1, 4000))) for k in range(7)]
    pooled = pool_statistics([statistics(c) for c in chunks] + [statistics([])])
    everything = np.concatenate(chunks)
    assert pooled["n"] == everything.size
    assert pooled["mean_m"] == pytest.approx(everything.mean(), rel=1e-12)
    assert pooled["std_m"] == pytest.approx(everything.std(), rel=1e-9)
    assert pooled["max_m"] == everything.max()


def test_pooling_of_nothing_is_none() -> None:
    assert pool_statistics([]) == {"mean_m": None, "std_m": None, "max_m": None, "n": 0}
    assert pool_statistics([statistics([]), {"n": 0}])["n"] == 0


def test_one_physics_run_reports_every_key() -> None:
    heard: list[dict[str, object]] = []
    result = run_sim_benchmark(runs=1, processes=1, loop_off=False, on_run=heard.append)
    assert heard == result["per_run"]  # each run's row is told as it finishes
    json.dumps(result)  # JSON-serialisable
    for key in (
        "runs",
        "grasp_success_rate",
        "success_rate",
        "pivot_rcm_mean_m",
        "pivot_rcm_std_m",
        "pivot_rcm_max_m",
        "pivot_n",
        "still_rcm_mean_m",
        "still_n",
        "max_slip_m",
        "max_wall_force_n",
        "mujoco_warnings",
        "real_time_factor",
        "controller_tick_p50_s",
        "controller_tick_p99_s",
        "pivot_rcm_mean_m_loop_off",
        "pivot_rcm_max_m_loop_off",
        "paper",
        "goals",
        "machine",
    ):
        assert key in result, key
    assert result["runs"] == 1
    assert result["grasp_success_rate"] == 1.0
    assert result["success_rate"] == 1.0, result["failures"]
    assert 0.0 < result["pivot_rcm_mean_m"] <= result["pivot_rcm_max_m"] < 1e-3
    assert 0.0 < result["pivot_rcm_std_m"] < 1e-3
    assert result["pivot_n"] > 1000
    assert result["still_n"] > 1000
    assert 0.0 < result["still_rcm_mean_m"] < 1e-3
    assert 0.0 <= result["max_slip_m"] < 0.05
    assert 0.0 <= result["max_slip_m_to_retraction"] <= result["max_slip_m"]
    assert result["place_success_rate"] == 1.0
    assert 0.0 <= result["max_place_error_m"] < 5e-3
    assert 0.0 <= result["max_wall_force_n"] < 10.0
    assert result["mujoco_warnings"] == 0
    assert result["real_time_factor"] > 0.0
    assert 0.0 < result["controller_tick_p50_s"] <= result["controller_tick_p99_s"] < 1.0
    assert result["pivot_rcm_mean_m_loop_off"] is None
    assert result["pivot_rcm_max_m_loop_off"] is None
    assert result["loop_off_reason"]
    assert result["paper"] == PAPER_TABLE_I
    assert result["goals"] == GOALS
    assert result["machine"]["cpu_count"] >= 1
    (row,) = result["per_run"]
    assert row["seed"] == 0
    assert row["rcm_loop"]
    assert row["status"] == "success"
    assert math.isclose(row["pivoting"]["mean_m"], result["pivot_rcm_mean_m"])
