"""The CLI's progress: plain lines without a terminal, a throttled live display on one."""

from __future__ import annotations

import io

import numpy as np
import pytest
from rich.console import Console

from trocar.cli.progress import RATE_WINDOW_S, UPDATE_S, RunProgress, phase_line, rcm_error, stage
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.task.physics import physics_phases
from trocar.task.record import PhaseOutcome

ROWS = tuple(row for phase in physics_phases() for row in phase.rows)
FULCRUM = np.array([0.5, 0.0, 0.3])


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def sample(t: float, *, offset: float = 0.0, wall_force: float = 0.0) -> WorldSample:
    """A sample whose shaft runs along z through the fulcrum shifted by ``offset`` along x."""
    tip = FULCRUM + np.array([offset, 0.0, -0.1])
    return WorldSample(
        t=t,
        q=np.zeros(7),
        qd=np.zeros(7),
        hand_qpos=np.zeros(8),
        tip=tip,
        axis=np.array([0.0, 0.0, -1.0]),
        flange=tip + np.array([0.0, 0.0, 0.4]),
        R_WT=np.eye(3),
        X_WI=np.eye(4),
        wall_force=wall_force,
        wall_active=False,
        rim_force=0.0,
        slip_m=float("nan"),
        slip_rad=float("nan"),
        tactile=np.zeros(96),
    )


def command(phase: str) -> Command:
    return Command(
        tau=np.zeros(7),
        hand=np.zeros(4),
        phase=phase,
        q_ref=np.zeros(7),
        tip_ref=np.full(3, np.nan),
        q_error_max=0.0,
    )


def text_console(*, terminal: bool) -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, force_terminal=terminal, width=100, color_system=None), out


def rendered(progress: RunProgress) -> str:
    console, out = text_console(terminal=False)
    console.print(progress.render())
    return out.getvalue()


def live_progress(clock: Clock) -> RunProgress:
    console, _ = text_console(terminal=True)
    progress = RunProgress(console, title="rp3b", live=True, clock=clock)
    progress.prepare(name="rp3b", mode="physics", rows=ROWS, fulcrum=FULCRUM)
    return progress


def test_the_rcm_error_is_the_distance_from_the_fulcrum_to_the_shaft_line() -> None:
    tip = np.array([1.0, 0.0, 0.0])
    assert rcm_error(np.zeros(3), tip, np.array([0.0, 0.0, 2.0])) == pytest.approx(1.0)
    assert rcm_error(np.array([1.0, 0.0, 5.0]), tip, np.array([0.0, 0.0, 1.0])) == 0.0
    axis = np.array([1.0, 1.0, 0.0])
    assert rcm_error(np.array([0.0, 1.0, 0.0]), np.zeros(3), axis) == pytest.approx(np.sqrt(0.5))


def test_without_a_terminal_each_ended_phase_is_one_line() -> None:
    console, out = text_console(terminal=False)
    progress = RunProgress(console, title="rp3b", clock=Clock())
    assert progress.live is False
    with progress:
        progress.prepare(name="rp3b", mode="physics", rows=ROWS, fulcrum=FULCRUM)
        progress.tick(sample(0.0), None)
        progress.phase_ended(
            PhaseOutcome(name="pick", status="success", planning_time_s=0.021, duration_s=10.174)
        )
        progress.phase_ended(
            PhaseOutcome(name="transport", status="failed", reason="no path", duration_s=1.0)
        )
        progress.phase_ended(PhaseOutcome(name="approach", status="skipped", reason="not run"))
    lines = out.getvalue().splitlines()
    assert lines == [
        "rp3b (physics): 12 phases, starting with home",
        "pick: success, 10.17 s simulated, 21 ms planning",
        "transport: failed, 1.00 s simulated, 0 ms planning: no path",
        "approach: skipped",
        "rp3b (physics): 3 phases in 0.0 s wall, 11.17 s simulated",
    ]


def test_a_long_reason_stays_on_one_line() -> None:
    reason = "the flange target is out of the arm's reach " * 5
    line = phase_line(PhaseOutcome(name="approach", status="failed", reason=reason))
    console, out = text_console(terminal=False)
    progress = RunProgress(console, title="x")
    progress.phase_ended(PhaseOutcome(name="approach", status="failed", reason=reason))
    assert out.getvalue() == line + "\n"


def test_the_live_figures_update_at_most_every_update_period() -> None:
    clock = Clock()
    progress = live_progress(clock)
    progress.tick(sample(1.0, offset=0.002, wall_force=0.5), command("pick"))
    first = rendered(progress)
    assert "simulated 1.00 s" in first
    assert "e_rcm 2.00e-03 m" in first
    assert "wall force 0.50 N" in first
    for k in range(1, 1000):
        progress.tick(sample(1.0 + k * 1e-3), command("pick"))
    assert rendered(progress) == first
    clock.now += UPDATE_S
    progress.tick(sample(2.0), command("pick"))
    assert "simulated 2.00 s" in rendered(progress)


def test_the_real_time_factor_is_simulated_over_wall_time_in_a_window() -> None:
    clock = Clock()
    progress = live_progress(clock)
    progress.tick(sample(10.0), command("pick"))
    assert "real-time factor -" in rendered(progress)
    clock.now += RATE_WINDOW_S
    progress.tick(sample(12.5), command("pick"))
    assert "real-time factor 2.50" in rendered(progress)


def test_the_live_display_counts_phases_and_lists_the_done_ones() -> None:
    clock = Clock()
    progress = live_progress(clock)
    assert "phase 1 of 12: home, planning" in rendered(progress)
    progress.phase_ended(PhaseOutcome(name="home", status="success"))
    assert "phase 2 of 12: pick, planning" in rendered(progress)
    progress.tick(sample(0.0), command("pick"))
    text = rendered(progress)
    assert "phase 2 of 12: pick, running" in text
    assert "planning [ms]" in text
    assert "simulated [s]" in text
    for name in ("pick", "transport"):
        progress.phase_ended(PhaseOutcome(name=name, status="success"))
    for name in ("approach", "insertion", "pivot", "still", "pivot_reverse", "still"):
        clock.now += UPDATE_S
        progress.tick(sample(0.0), command(name))
    assert "phase 9 of 12: still, running" in rendered(progress)


def test_a_stage_prints_its_start_and_end_without_a_terminal() -> None:
    console, out = text_console(terminal=False)
    with stage(console, "bench rcm: 5 tasks"):
        pass
    start, end = out.getvalue().splitlines()
    assert start == "bench rcm: 5 tasks ..."
    assert end.startswith("bench rcm: 5 tasks: done in ")
    with stage(None, "silent"):
        pass
