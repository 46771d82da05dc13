"""The numbered examples run on their own and print what their docstrings promise."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(name: str) -> str:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_there_are_three_numbered_examples_with_a_title() -> None:
    names = sorted(p.name for p in EXAMPLES.glob("[0-9][0-9]_*.py"))
    assert names == [
        "01_step_the_world.py",
        "02_track_a_joint_move.py",
        "03_pivot_with_the_rcm_loop.py",
    ]
    for name in names:
        assert (EXAMPLES / name).read_text().startswith('"""')


def test_stepping_the_world_holds_the_arm_for_a_second() -> None:
    out = run("01_step_the_world.py")
    assert "ticks: 1000" in out
    error = float(re.search(r"largest joint error: (\S+) rad", out).group(1))  # type: ignore[union-attr]
    assert error < 0.1  # a stiff PD on top of gravity compensation
    assert "MuJoCo warnings: 0" in out


def test_a_planned_joint_move_is_tracked_to_a_small_error() -> None:
    out = run("02_track_a_joint_move.py")
    error = float(re.search(r"largest joint error (\S+) rad", out).group(1))  # type: ignore[union-attr]
    assert error < 1e-3
    assert "saturated ticks: 0, MuJoCo warnings: 0" in out


@pytest.mark.filterwarnings("error")
def test_the_pivot_example_keeps_the_shaft_on_the_trocar_point() -> None:
    out = run("03_pivot_with_the_rcm_loop.py")
    assert "status: success" in out
    mean = float(re.search(r"pivot: RCM error mean (\S+) m", out).group(1))  # type: ignore[union-attr]
    assert mean < 2e-7


def test_the_fault_scenarios_are_rp3b_with_their_tables() -> None:
    from trocar.scenario import load_scenario, resolve_scenario

    rp3b = load_scenario(resolve_scenario("rp3b")).to_dict()
    files = sorted((EXAMPLES / "faults").glob("*.toml"))
    assert len(files) == 8
    for path in files:
        spec = load_scenario(path).to_dict()
        assert spec["faults"], path.name  # at least one fault is on
        differ = {k for k in rp3b if k not in ("name", "description") and spec[k] != rp3b[k]}
        assert differ <= {"faults", "rcm_loop", "safety", "path"}, (path.name, differ)
        assert f"trocar run examples/faults/{path.name}" in path.read_text()
