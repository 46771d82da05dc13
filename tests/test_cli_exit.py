"""trocar run's exit codes (DESIGN.md), each with one line and no traceback."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

import trocar.task
from trocar.cli.app import app

runner = CliRunner()

UNREACHABLE_PORT = """
name = "far_port"

[port]
name = "custom"
position = [5.0, 5.0, 5.0]
rotation_x = 0.0

[path]
kind = "line"
p1 = [-0.03, 0.0, -0.1]
p2 = [0.03, 0.0, -0.1]
"""


def assert_no_traceback(output: str) -> None:
    assert "Traceback" not in output
    assert 'File "' not in output


def raising(error: BaseException) -> object:
    def run_scenario(*args: object, **kwargs: object) -> None:
        raise error

    return run_scenario


def returning(status: str, run_dir: Path) -> object:
    summary = {"scenario": "rp3b", "mode": "physics", "status": status, "phases": []}

    def run_scenario(*args: object, **kwargs: object) -> SimpleNamespace:
        return SimpleNamespace(run_dir=run_dir, summary=summary, status=status)

    return run_scenario


def test_a_phase_that_does_not_plan_exits_1_with_the_planners_reason(tmp_path: Path) -> None:
    scenario = tmp_path / "far_port.toml"
    scenario.write_text(UNREACHABLE_PORT)
    out = tmp_path / "run"
    result = runner.invoke(
        app, ["run", str(scenario), "--mode", "kinematic", "--out", str(out), "--quiet"]
    )
    assert result.exit_code == 1, result.output
    assert "the insertion start is unreachable" in result.stdout
    assert result.stderr == ""
    assert_no_traceback(result.output)


def test_an_unknown_mode_exits_2_and_lists_the_modes() -> None:
    result = runner.invoke(app, ["run", "port_F2", "--mode", "dynamics"])
    assert result.exit_code == 2
    text = " ".join(result.output.split())
    assert "'physics'" in text
    assert "'kinematic'" in text


def test_an_out_path_under_a_file_exits_2_with_one_message(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = runner.invoke(
        app, ["run", "port_F2", "--mode", "kinematic", "--out", str(blocker / "sub"), "--quiet"]
    )
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ")
    assert len(result.stderr.splitlines()) == 1
    assert_no_traceback(result.output)


def test_a_read_only_out_directory_exits_2_with_one_message(tmp_path: Path) -> None:
    out = tmp_path / "read_only"
    out.mkdir()
    out.chmod(0o555)
    try:
        if os.access(out, os.W_OK):
            pytest.skip("this user (root) can write into a read-only directory")
        arguments = ["run", "port_F2", "--mode", "kinematic", "--out", str(out), "--quiet"]
        result = runner.invoke(app, arguments)
    finally:
        out.chmod(0o755)
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ")
    assert len(result.stderr.splitlines()) == 1
    assert_no_traceback(result.output)


def test_an_aborted_run_exits_3(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(trocar.task, "run_scenario", returning("aborted", tmp_path))
    result = runner.invoke(app, ["run", "rp3b", "--quiet"])
    assert result.exit_code == 3, result.output
    assert f"run directory: {tmp_path}" in result.stdout


def test_an_internal_error_exits_4_in_one_line_naming_the_log(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    error = RuntimeError("index 0 is out of bounds")
    error.run_dir = tmp_path  # type: ignore[attr-defined]
    monkeypatch.setattr(trocar.task, "run_scenario", raising(error))
    result = runner.invoke(app, ["run", "rp3b", "--quiet"])
    assert result.exit_code == 4
    expected = (
        f"error: RuntimeError: index 0 is out of bounds (traceback in {tmp_path / 'error.log'})"
    )
    assert result.stderr.splitlines() == [expected]
    assert result.stdout == ""
    assert_no_traceback(result.output)


def test_an_interrupt_exits_130_and_says_where_the_run_directory_is(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    error = KeyboardInterrupt()
    error.run_dir = tmp_path  # type: ignore[attr-defined]
    monkeypatch.setattr(trocar.task, "run_scenario", raising(error))
    result = runner.invoke(app, ["run", "rp3b", "--quiet"])
    assert result.exit_code == 130
    assert result.stderr.splitlines() == [
        f"interrupted; the run directory keeps what ran: {tmp_path}"
    ]
    assert_no_traceback(result.output)


def test_an_internal_error_of_a_benchmark_exits_4_in_one_line(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import trocar.bench.rcm

    monkeypatch.setattr(trocar.bench.rcm, "run_rcm_benchmark", raising(ValueError("no tasks")))
    result = runner.invoke(app, ["bench", "rcm", "--json"])
    assert result.exit_code == 4
    assert result.stderr.splitlines() == [
        "bench rcm: 1000 tasks, 20 repeats per path type ...",
        "error: ValueError: no tasks (TROCAR_TRACEBACK=1 shows the traceback)",
    ]
    assert result.stdout == ""


def test_an_os_error_of_the_run_exits_2(monkeypatch: pytest.MonkeyPatch) -> None:
    error = PermissionError(13, "Permission denied", "runs/x/summary.json")
    monkeypatch.setattr(trocar.task, "run_scenario", raising(error))
    result = runner.invoke(app, ["run", "rp3b", "--quiet"])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == ["error: Permission denied: runs/x/summary.json"]


def test_a_dry_run_that_plans_exits_0_and_one_that_does_not_exits_1(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", "rp3b", "--dry-run"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    for header in ("planning [ms]", "planned duration [s]", "pivot_reverse", "place"):
        assert header in text
    assert "rp3b: planning every phase ..." in result.stderr
    scenario = tmp_path / "far_port.toml"
    scenario.write_text(UNREACHABLE_PORT)
    result = runner.invoke(app, ["run", str(scenario), "--dry-run", "--quiet"])
    assert result.exit_code == 1, result.output
    assert "does not plan in transport" in result.stdout
    assert "the insertion start is unreachable" in result.stdout
    assert result.stderr == ""
    assert_no_traceback(result.output)


def test_the_cli_names_the_error_log_as_the_run_does() -> None:
    import trocar.cli.app as cli
    import trocar.task.run as run

    assert cli.ERROR_LOG == run.ERROR_LOG
