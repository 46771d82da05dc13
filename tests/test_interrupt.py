"""An error or an interrupt in the middle of a run keeps every tick that ran, and says where."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from trocar.errors import interrupt_of
from trocar.scenario import load_scenario, resolve_scenario, scenario_from_text
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.task import run_scenario
from trocar.task.context import PhysicsOptions
from trocar.task.run import ERROR_LOG
from trocar.task.rundir import RunDirectoryError

SCENARIO = load_scenario(resolve_scenario("rp3b"))


class Breaks:
    """A monitor that raises once the simulated time reaches ``t`` [s] (a bug, not a stop)."""

    name = "breaks"

    def __init__(self, t: float) -> None:
        self.t = t

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        if sample.t >= self.t:
            raise RuntimeError(f"broken at t = {sample.t:.3f} s")
        return None


def rows_of(run_dir: Path) -> tuple[list[str], int]:
    """The header and the row count of the run's time series."""
    table = pq.read_table(run_dir / "timeseries.parquet")
    return table.column_names, table.num_rows


def test_an_error_in_a_phase_leaves_the_ticks_that_ran_and_a_traceback(tmp_path: Path) -> None:
    out = tmp_path / "broken"
    options = PhysicsOptions(monitors=(Breaks(0.2),))
    with pytest.raises(RuntimeError, match=r"broken at t = 0\.200 s") as raised:
        run_scenario(SCENARIO, out=out, physics_options=options)
    assert raised.value.run_dir == out  # type: ignore[attr-defined]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "error"
    assert summary["failure"]["phase"] == "pick"
    assert summary["failure"]["reason"] == "RuntimeError: broken at t = 0.200 s"
    rows_ = [(row["name"], row["status"]) for row in summary["phases"]]
    assert rows_[:2] == [("home", "success"), ("pick", "error")]
    assert {status for _, status in rows_[2:]} == {"skipped"}
    assert len(rows_) == 12
    header, n = rows_of(out)
    assert header == summary["columns"]
    assert n == 200  # ticks 0 .. 199 ran; the one at 0.2 s raised
    log = (out / ERROR_LOG).read_text()
    assert "Traceback" in log
    assert "RuntimeError: broken at t = 0.200 s" in log
    assert (out / "report.html").is_file()


class InterruptedInCompiledCode:
    """A monitor that, at ``t`` [s], fails as a numba call does when a Ctrl-C lands inside it."""

    name = "interrupted_in_compiled_code"

    def __init__(self, t: float) -> None:
        self.t = t

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        if sample.t >= self.t:
            error = SystemError(
                "CPUDispatcher(<function _law>) returned a result with an exception set"
            )
            raise error from KeyboardInterrupt()
        return None


def test_interrupt_of_finds_the_ctrl_c_behind_a_system_error() -> None:
    interrupt = KeyboardInterrupt()
    wrapped = SystemError("returned a result with an exception set")
    wrapped.__cause__ = interrupt
    assert interrupt_of(interrupt) is interrupt
    assert interrupt_of(wrapped) is interrupt
    assert interrupt_of(SystemError("no cause")) is None
    assert interrupt_of(RuntimeError("x")) is None
    other = SystemError("caused by a bug")
    other.__cause__ = ValueError("bug")
    assert interrupt_of(other) is None


def test_a_ctrl_c_inside_a_compiled_call_is_an_interrupt_with_the_ticks_kept(
    tmp_path: Path,
) -> None:
    out = tmp_path / "interrupted_compiled"
    options = PhysicsOptions(monitors=(InterruptedInCompiledCode(0.2),))
    with pytest.raises(KeyboardInterrupt):
        run_scenario(SCENARIO, out=out, physics_options=options)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["failure"] == {"phase": "pick", "reason": "interrupted (Ctrl-C)"}
    assert not (out / ERROR_LOG).exists()
    _, n = rows_of(out)
    assert n == 200


class Reached:
    """A monitor that writes ``path`` once the simulated time reaches ``t`` [s]."""

    name = "reached"

    def __init__(self, t: float, path: str) -> None:
        self.t, self.path, self.done = t, path, False

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        if not self.done and sample.t >= self.t:
            self.done = True
            Path(self.path).write_text(f"{sample.t}")
        return None


# Early in the pick, and in the pivot (from 27.1 to 34.9 s of rp3b's 63 simulated seconds): the
# Ctrl-C is sent as soon as the child's simulation has reached that time, whatever the speed of
# the machine.
@pytest.mark.parametrize(("after_sim_s", "phase"), [(3.0, "pick"), (31.0, "pivot")])
def test_ctrl_c_keeps_the_time_series_the_report_and_the_phase_it_stopped_in(
    tmp_path: Path, after_sim_s: float, phase: str
) -> None:
    out, marker = tmp_path / "interrupted", tmp_path / "reached"
    code = (  # Ctrl-C as in a terminal, whatever the shell that started the tests ignores
        "import signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_interrupt import Reached\n"
        "from trocar.scenario import load_scenario, resolve_scenario\n"
        "from trocar.task import run_scenario\n"
        "from trocar.task.context import PhysicsOptions\n"
        f"options = PhysicsOptions(monitors=(Reached({after_sim_s}, {str(marker)!r}),))\n"
        f"run_scenario(load_scenario(resolve_scenario('rp3b')), out={str(out)!r},"
        " physics_options=options)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], env={**os.environ}, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 600.0
    while not marker.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    if not marker.exists():
        child.kill()
        pytest.fail(
            f"the run never reached {after_sim_s} s: {child.communicate()[1].decode()[-2000:]}"
        )
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode != 0, err.decode()[-3000:]
    assert b"KeyboardInterrupt" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    phases = summary["phases"]
    stopped = [row for row in phases if row["status"] == "interrupted"]
    assert [row["name"] for row in stopped] == [phase]
    assert summary["failure"] == {"phase": phase, "reason": "interrupted (Ctrl-C)"}
    k = phases.index(stopped[0])
    assert all(row["status"] == "success" for row in phases[:k])
    assert all(row["status"] == "skipped" for row in phases[k + 1 :])
    header, n = rows_of(out)
    assert header == summary["columns"]
    logged = sum(row["samples"] for row in phases)
    assert n == logged > 0
    assert (out / "report.html").is_file()


@pytest.mark.parametrize(
    "text",
    [
        '[port]\nname = "custom"\nposition = [5, 5, 5]\nrotation_x = 0\n',
        '[port]\nname = "custom"\nposition = [-0.6, 0, 0.4]\nrotation_x = 0\n',
        "[motion]\napproach_height = 0.3\n",
    ],
    ids=["far", "behind", "approach_height_max"],
)
def test_a_port_out_of_reach_is_a_failed_phase_with_the_planners_reason(
    tmp_path: Path, text: str
) -> None:
    out = tmp_path / "unreachable"
    result = run_scenario(scenario_from_text(text), mode="kinematic", out=out)
    assert result.status == "failed"
    failure = result.summary["failure"]
    assert failure["phase"] == "approach"
    assert "the insertion start is unreachable" in failure["reason"]
    assert (out / "report.html").is_file()
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"


def test_a_run_directory_that_cannot_be_made_is_one_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    with pytest.raises(RunDirectoryError, match="cannot create run directory"):
        run_scenario(SCENARIO, mode="kinematic", out=blocker / "run")


def test_a_phase_interrupted_before_its_first_logged_tick_is_cut_short_without_rows() -> None:
    """An interrupt between tick loops (the phase's ticks not yet in the journal): its first row
    stopped, the others skipped; no rows are invented."""
    from trocar.sim.loop import empty_log
    from trocar.task.physics import _cut_parts

    parts = _cut_parts(
        ("descend", "close", "lift"), empty_log(), "interrupted", "interrupted (Ctrl-C)"
    )
    assert [(p.name, p.status) for p in parts] == [
        ("descend", "interrupted"),
        ("close", "skipped"),
        ("lift", "skipped"),
    ]
    assert parts[0].reason == "interrupted (Ctrl-C)"
    assert parts[1].reason == "not run: descend interrupted"
