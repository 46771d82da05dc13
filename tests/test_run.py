"""The main job writes a complete run directory whose summary matches its time series."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from trocar.rcm.paths import Circle
from trocar.results.series import TimeSeries, read_timeseries
from trocar.scenario import load_scenario
from trocar.scenario.catalog import resolve_scenario
from trocar.task import run_scenario
from trocar.task.run import ModeError
from trocar.task.rundir import RunDirectoryError


@pytest.fixture(scope="module")
def rp3b_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "rp3b"
    result = run_scenario(load_scenario(resolve_scenario("rp3b")), mode="kinematic", out=out)
    assert result.status == "success", result.summary.get("failure")
    return out


def load_series(run_dir: Path) -> TimeSeries:
    series, notes = read_timeseries(run_dir)
    assert series is not None, notes
    return series


def test_run_directory_is_complete(rp3b_run: Path) -> None:
    names = {p.name for p in rp3b_run.iterdir()}
    assert {"scenario.toml", "summary.json", "timeseries.parquet"} <= names
    assert not [n for n in names if n.endswith(".tmp")]
    again = load_scenario(rp3b_run / "scenario.toml")
    assert again.to_toml() == load_scenario(resolve_scenario("rp3b")).to_toml()


def test_summary_matches_the_time_series(rp3b_run: Path) -> None:
    summary = json.loads((rp3b_run / "summary.json").read_text())
    series = load_series(rp3b_run)
    phase = series.phase
    e = series["e_rcm"]
    pivoting = np.isin(phase, ["pivot", "pivot_reverse"])
    stats = summary["rcm"]["pivoting"]
    assert stats["n"] == int(pivoting.sum())
    assert stats["mean_m"] == pytest.approx(e[pivoting].mean(), rel=1e-12)
    assert stats["max_m"] == pytest.approx(e[pivoting].max(), rel=1e-12)
    still = phase == "still"
    assert summary["rcm"]["still"]["n"] == int(still.sum())
    rows = {row["name"] for row in summary["phases"]}
    assert rows == {"approach", "insertion", "pivot", "still", "pivot_reverse", "retraction"}
    assert sum(row["samples"] for row in summary["phases"]) == phase.size
    assert series["t"][-1] == pytest.approx(summary["duration_s"], abs=1e-12)
    assert np.all(np.diff(series["t"]) > 0)
    assert np.max(np.diff(series["t"])) <= 1e-3 + 1e-12


def test_kinematic_rp3b_keeps_the_true_rcm_error_below_a_nanometre(rp3b_run: Path) -> None:
    series = load_series(rp3b_run)
    constrained = series.phase != "approach"
    assert series["e_rcm"][constrained].max() <= 1e-9
    # Independent recomputation from the logged tip, axis and fulcrum columns.
    p = np.stack([series[f"tip_{c}"] for c in "xyz"], axis=1)
    d = np.stack([series[f"axis_{c}"] for c in "xyz"], axis=1)
    o = np.stack([series[f"fulcrum_{c}"] for c in "xyz"], axis=1)
    t = ((o - p) * d).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(np.linalg.norm(o - p - t * d, axis=1), series["e_rcm"], atol=1e-13)
    # The tip tracks the planned path (interpolation error only).
    cartesian = np.isin(series.phase, ["insertion", "pivot", "pivot_reverse", "retraction"])
    assert series["tip_error"][cartesian].max() <= 1e-6
    # The pivot reached the end of the rp3b line: 0.1 m sideways, 0.1 m deep.
    assert np.ptp(series["tip_y"][series.phase == "pivot"]) > 0.09


def test_a_failing_pivot_leaves_a_complete_directory_with_the_reason(tmp_path: Path) -> None:
    scenario = load_scenario(resolve_scenario("rp3b"))
    wide = replace(scenario, path=Circle([0.0, 0.0, -0.1], 0.1))
    result = run_scenario(wide, mode="kinematic", out=tmp_path / "wide")
    summary = json.loads((tmp_path / "wide" / "summary.json").read_text())
    assert result.status == "failed"
    assert summary["status"] == "failed"
    assert summary["failure"]["phase"] == "pivot"
    assert "s = " in summary["failure"]["reason"]
    assert set(load_series(tmp_path / "wide").phase) == {"approach", "insertion"}


def test_an_existing_run_directory_is_never_overwritten(tmp_path: Path) -> None:
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "keep.txt").write_text("data")
    with pytest.raises(RunDirectoryError, match="already exists and is not empty"):
        run_scenario(
            load_scenario(resolve_scenario("rp3b")), mode="kinematic", out=tmp_path / "busy"
        )
    assert (tmp_path / "busy" / "keep.txt").read_text() == "data"


def test_an_unknown_mode_is_refused_with_the_allowed_modes(tmp_path: Path) -> None:
    with pytest.raises(ModeError, match="allowed: 'kinematic', 'physics'"):
        run_scenario(load_scenario(resolve_scenario("rp3b")), mode="dynamic", out=tmp_path / "p")  # type: ignore[arg-type]
    assert not (tmp_path / "p").exists()
