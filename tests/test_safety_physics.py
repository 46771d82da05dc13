"""A safety abort in physics, its run directory, and the determinism of runs with faults.

The abort: rp3b with a 2 cm pivot, and the patient moving 4 mm sideways 0.3 s into the pivot
(``[faults.fulcrum_shift]``). Without fulcrum tracking the shaft falls behind the trocar point,
the RCM error passes 1 mm (measured: it trips at 1.01 mm, 0.51 N), the run holds and retracts
along the shaft with the pivot point yielding to the wall force, and the tip comes out with the
wall force below its 2 N limit (measured: at most 0.68 N while the patient goes on moving).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from trocar.cli.app import RUN_STATUS_EXIT
from trocar.results.metrics import RCM_PHASES
from trocar.results.series import TIMESERIES, read_timeseries
from trocar.robots import instrument
from trocar.scenario import scenario_from_text
from trocar.sim import SceneModel
from trocar.task import run_scenario
from trocar.task.phases import Pick, StartAtHome
from trocar.task.physics import run_physics
from trocar.task.run import true_fulcrum
from trocar.task.writer import metrics_of, summary_of

pytestmark = pytest.mark.filterwarnings("error")

SHIFT = """
name = "shift"
[path]
kind = "line"
p1 = [0.0, 0.0, -0.1]
p2 = [0.0, 0.02, -0.1]
[motion]
dwell = 0.2
[faults.fulcrum_shift]
time_s = 0.3
offset_m = [0.0, 0.004, 0.0]
"""


def read(run_dir: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    summary = json.loads((run_dir / "summary.json").read_text())
    series, notes = read_timeseries(run_dir)
    assert series is not None, notes
    columns = {name: series[name] for name in series.columns}
    columns["phase"] = series.phase
    return summary, columns


@pytest.fixture(scope="module")
def aborted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], Any]:
    out = tmp_path_factory.mktemp("abort") / "shift"
    run_scenario(scenario_from_text(SHIFT), mode="physics", out=out)
    summary, ts = read(out)
    return out, summary, ts


def test_a_moved_patient_trips_the_rcm_limit_and_the_run_aborts(aborted) -> None:  # type: ignore[no-untyped-def]
    out, summary, _ = aborted
    assert {p.name for p in out.iterdir()} >= {
        "scenario.toml",
        "summary.json",
        TIMESERIES,
        "report.html",
    }
    assert summary["status"] == "aborted"
    assert RUN_STATUS_EXIT["aborted"] == 3
    assert summary["failure"]["phase"] == "pivot"
    abort = summary["abort"]
    assert abort["monitor"] == "rcm_max"
    assert abort["phase"] == "pivot"
    assert abort["value"] > abort["limit"] == 1e-3
    assert abort["e_rcm_m"] == abort["value"]
    # The wall is a linear spring: lambda e_s >= lambda e_rcm at the trip.
    assert abort["wall_force_n"] >= 500.0 * abort["e_rcm_m"] * (1 - 1e-6)


def test_the_retraction_brings_the_tip_out_with_the_wall_force_bounded(aborted) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = aborted
    abort = summary["abort"]
    assert abort["retraction_status"] == "success"
    assert abort["tip_out"] is True
    assert abort["retraction_wall_force_max_n"] < 2.0  # safety.wall_force_max
    rows = [r["name"] for r in summary["phases"]]
    assert rows.index("safety_retraction") == rows.index("pivot") + 5  # after the skipped rows
    retracting = ts["phase"] == "safety_retraction"
    assert retracting.any()
    assert np.max(ts["wall_force"][retracting]) == pytest.approx(
        abort["retraction_wall_force_max_n"],
        rel=2**-23,  # float32 in the file
    )
    # The retraction moves the tip back along the shaft: 0.1 m deep, then 2 cm out.
    tip = np.stack([ts[f"tip_{c}"][retracting] for c in "xyz"], axis=1)
    assert np.linalg.norm(tip[-1] - tip[0]) == pytest.approx(0.12, abs=0.005)


def test_the_time_series_logs_the_moving_trocar_point(aborted) -> None:  # type: ignore[no-untyped-def]
    _, _, ts = aborted
    fulcrum = true_fulcrum(SceneModel(), scenario_from_text(SHIFT))
    assert ts["fulcrum_y"][0] == fulcrum[1]
    assert ts["fulcrum_y"][-1] == pytest.approx(fulcrum[1] + 0.004, abs=1e-12)
    assert np.all(np.diff(ts["fulcrum_y"]) >= 0.0)


def test_the_same_seed_with_faults_gives_a_bit_identical_run() -> None:
    """Two truncated runs (home and pick) with tracker, torque noise and an impulse."""
    text = """
name = "det"
seed = 5
[faults.tracker]
position_std_m = 0.00025
rate_hz = 60.0
latency_s = 0.02
[faults.torque_noise]
std_nm = 0.2
[faults.impulse]
phase = "pick"
time_s = 1.0
force_n = [0.0, 2.0, 0.0]
"""
    scenario = scenario_from_text(text)
    fulcrum = true_fulcrum(SceneModel(), scenario)
    records = [
        run_physics(scenario, phases=(StartAtHome(), Pick()), fulcrum=fulcrum) for _ in range(2)
    ]
    a, b = (r.log for r in records)
    assert a.n == b.n > 1000
    for name in a.arrays:
        floats = a[name].dtype.kind == "f"
        assert np.array_equal(a[name], b[name], equal_nan=floats), name
    summaries = [summary_of(r, metrics_of(r)) for r in records]
    for key in ("rcm", "manipulability", "tip_error_max_m", "joint_speed_max_fraction"):
        assert summaries[0][key] == summaries[1][key]
    clean = run_physics(
        scenario_from_text('name = "det"\nseed = 5'),
        phases=(StartAtHome(), Pick()),
        fulcrum=fulcrum,
    )
    assert not np.array_equal(clean.log["tau"], a["tau"])  # the faults did act
    # The tracked tip carries the tracker's noise (0.25 mm per axis at 60 Hz, 20 ms late), the
    # clean tracker none, also while the hand holds the instrument.
    for log, low, high in ((a, 2e-4, 5e-3), (clean.log, 0.0, 1e-9)):
        X = np.asarray(log["X_WI"])
        tracked = np.einsum("nij,j->ni", X[:, :3, :3], instrument.P_IT) + X[:, :3, 3]
        off = np.linalg.norm(tracked - np.asarray(log["tip"]), axis=1)
        assert low <= np.median(off) <= high


def test_the_faults_benchmark_classifies_a_real_run_directory(aborted) -> None:  # type: ignore[no-untyped-def]
    """The benchmark reads the run directory's Parquet series: the abort is classified safe."""
    from trocar.bench.faults import classify_run

    out, summary, ts = aborted
    tables = {"faults": {"fulcrum_shift": {"time_s": 0.3, "offset_m": [0.0, 0.004, 0.0]}}}
    job = {"type": "fulcrum_shift", "size": "large", "seed": 0, "tables": tables}
    row = classify_run(out, scenario_from_text(SHIFT), job)
    assert row["nan"] is False
    assert row["status"] == "aborted"
    assert row["outcome"] == "aborted_safely"
    # The largest RCM error in the port from the fault's start (0.3 s into the pivot) on.
    t, phase = ts["t"], ts["phase"]
    start = t[np.flatnonzero(phase == "pivot")[0]] + 0.3
    port = np.isin(phase, RCM_PHASES) & (t >= start)
    # The tick that tripped stopped the loop unlogged: the abort block's value counts too.
    abort = summary["abort"]
    assert row["max_rcm_error_m"] == max(np.max(ts["e_rcm"][port]), abort["e_rcm_m"]) > 1e-3
    assert row["max_wall_force_n"] >= summary["abort"]["retraction_wall_force_max_n"]
