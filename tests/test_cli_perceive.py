"""trocar perceive and trocar bench vision on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from trocar.cli.app import app
from trocar.robots import scene

runner = CliRunner()


def test_perceive_prints_each_instrument_and_a_separate_truth_and_writes_images(
    tmp_path: Path,
) -> None:
    spec = tmp_path / "placed.toml"
    spec.write_text(
        '[[table.instruments]]\nname = "instrument_2"\nxy = [-0.41, -0.55]\nyaw_deg = 12.0\n'
        "[camera]\nlight_scale = 0.8\n"
    )
    result = runner.invoke(app, ["perceive", str(spec), "--json", "--out", str(tmp_path / "img")])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    rows = {row["name"]: row for row in data["instruments"]}
    assert set(rows) == set(scene.INSTRUMENT_NAMES)
    for name, row in rows.items():
        assert row["detected"] is True
        assert set(row) >= {"name", "detected", "position_m", "quaternion_wxyz", "axis"}
        assert abs(np.linalg.norm(row["axis"]) - 1.0) < 1e-12
        truth = data["truth"][name]
        error = np.linalg.norm(np.subtract(row["position_m"], truth["position_m"]))
        assert abs(error - truth["position_error_m"]) < 1e-12
        assert truth["position_error_m"] < 2.5e-3
    # The placed instrument's truth is where the scenario put it (it settles by < 1 mm).
    np.testing.assert_allclose(
        data["truth"]["instrument_2"]["position_m"][:2], [-0.41, -0.55], atol=1e-3
    )
    for side in ("left", "right"):
        assert (tmp_path / "img" / f"{side}.png").stat().st_size > 10_000


def test_perceive_refuses_a_bad_placement_with_exit_2() -> None:
    result = runner.invoke(app, ["perceive", "rp3b", "--seed", "-1"])
    assert result.exit_code == 2


def test_perceive_names_the_key_of_an_overlap(tmp_path: Path) -> None:
    spec = tmp_path / "overlap.toml"
    spec.write_text('[[table.instruments]]\nname = "instrument_1"\nxy = [-0.43, -0.53]\n')
    result = runner.invoke(app, ["perceive", str(spec)])
    assert result.exit_code == 2
    assert "table.instruments" in result.output
    assert "overlap" in result.output


def test_bench_vision_static_reports_the_issue_keys() -> None:
    result = runner.invoke(app, ["bench", "vision", "--placements", "1", "--static-only", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    for key in (
        "detection_rate",
        "identification_rate",
        "position_error_mean_m",
        "position_error_max_m",
        "axis_error_mean_rad",
        "axis_error_max_rad",
        "roll_error_mean_rad",
        "frame_ms_median",
        "port_position_error_mean_m",
        "port_position_error_max_m",
        "port_axis_error_mean_rad",
    ):
        assert key in data, key
    assert data["detection_rate"] == 1.0
    assert data["identification_rate"] == 1.0
    assert 0.0 < data["position_error_mean_m"] <= data["position_error_max_m"] < 5e-3
    assert data["dynamic"] is False
