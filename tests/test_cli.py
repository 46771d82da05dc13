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
    data = json.loads(result.stdout)
    assert data["poses"] == 50
    assert data["max_position_error_m"] <= 1e-10


def test_run_writes_the_report_and_says_where(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", "port_F2", "--mode", "kinematic", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "report.html").is_file()
    assert f"report: {out / 'report.html'}" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"
    for unit in ("[ms]", "[s]", "[m]"):
        assert unit in result.stdout
    for header in ("mean [m]", "std [m]", "max [m]", "paper mean [m]"):
        assert header in result.stdout
    tables = [line for line in result.stdout.splitlines() if not line.startswith(("run ", "rep"))]
    assert max(len(line) for line in tables) <= 80
    progress = result.stderr.splitlines()
    assert progress[0] == "port_F2 (kinematic): 7 phases, starting with approach"
    assert progress[2].startswith("insertion: success, ")
    assert progress[2].endswith(" ms planning")
    assert len(progress) == 1 + 7 + 1
    assert "starting with" not in result.stdout


def test_bench_tables_show_their_units_and_json_stays_clean() -> None:
    arguments = ["bench", "rcm", "--tasks", "5", "--repeats", "1"]
    table = runner.invoke(app, arguments)
    assert table.exit_code == 0, table.output
    for header in ("plan [ms]", "length [m]", "max RCM error [m]"):
        assert header in table.stdout
    assert table.stderr.startswith("bench rcm: 5 tasks")
    as_json = runner.invoke(app, [*arguments, "--json"])
    assert as_json.exit_code == 0, as_json.output
    assert json.loads(as_json.stdout)["tasks"] == 5
    assert "done in" in as_json.stderr


def test_run_help_lists_the_modes_the_default_directory_and_the_dry_run() -> None:
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    text = " ".join(result.output.replace("│", " ").split())
    assert "physics|kinematic" in text.replace(" ", "")
    assert "runs/UTC-STAMP-NAME" in text
    for option in ("--dry-run", "--quiet", "--seed"):
        assert option in text
    plan = runner.invoke(app, ["bench", "plan", "--help"])
    assert "[s]" in plan.output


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
