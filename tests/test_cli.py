"""The trocar command line: help, bad input, benchmarks as JSON, a run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from trocar.cli.app import app
from trocar.errors import TrocarError
from trocar.task.physics import PhysicsOptions

runner = CliRunner()


def test_help_lists_every_command() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("run", "bench"):
        assert command in result.output
    bench = runner.invoke(app, ["bench", "--help"])
    assert "ik" in bench.output
    assert "rcm" in bench.output


def test_an_unknown_scenario_exits_2_and_lists_the_shipped_ones() -> None:
    result = runner.invoke(app, ["run", "no_such_scenario"])
    assert result.exit_code == 2
    assert "shipped: circle, helix" in " ".join(result.output.split())


def test_a_misspelt_key_is_named_with_its_table(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[motion]\ntip_sped = 1\n")
    result = runner.invoke(app, ["run", str(bad)])
    assert result.exit_code == 2
    text = " ".join(result.output.split())
    assert "unknown key 'motion.tip_sped'; allowed keys of [motion]: tip_speed" in text


def test_bench_ik_prints_one_json_object() -> None:
    result = runner.invoke(app, ["bench", "ik", "--json", "--poses", "50", "--numeric-poses", "2"])
    assert result.exit_code == 0
    data = json.loads(result.output)
    assert data["poses"] == 50
    assert data["max_position_error_m"] <= 1e-10


def test_run_writes_the_report_and_says_where(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", "port_F2", "--mode", "kinematic", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "report.html").is_file()
    assert "report:" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"


def test_run_defaults_to_physics(monkeypatch: pytest.MonkeyPatch) -> None:
    import trocar.task

    modes: list[tuple[str, dict[str, object]]] = []

    def recorded(scenario: object, *, mode: str, out: object, **options: object) -> None:
        modes.append((mode, options))
        raise TrocarError("stopped before running")

    monkeypatch.setattr(trocar.task, "run_scenario", recorded)
    result = runner.invoke(app, ["run", "rp3b"])
    assert result.exit_code == 2
    assert "stopped before running" in result.output
    runner.invoke(app, ["run", "rp3b", "--no-rcm-loop"])
    (default, _), (off, off_options) = modes
    assert default == off == "physics"
    options = off_options["physics_options"]
    assert isinstance(options, PhysicsOptions)
    assert options.rcm_loop is False
    assert options.monitors == PhysicsOptions().monitors == ()
