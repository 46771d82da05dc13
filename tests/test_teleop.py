"""Teleoperation: the master-to-tip mapping, and scripted commands moving the tip in physics."""

from __future__ import annotations

import inspect
import time
from pathlib import Path

import numpy as np
import pytest

from trocar.cli.bench_teleop import bench_teleop
from trocar.errors import TrocarError
from trocar.kinematics import fk
from trocar.rcm.metrics import rcm_error
from trocar.scenario import load_scenario, resolve_scenario, scenario_from_text
from trocar.teleop import TeleopOptions, TeleopSession, TipCommander, pivot_ik
from trocar.viewer.replay import load_replay

#: A port frame: the trocar point at (0.5, 0, 1) m, z out of the body (world z).
X_WF = np.eye(4)
X_WF[:3, 3] = (0.5, 0.0, 1.0)
TIP = np.array([0.5, 0.0, 0.9])


def commander(**options: float) -> TipCommander:
    return TipCommander(X_WF, TIP, max_insertion=0.3, options=TeleopOptions(**options))


def settle(c: TipCommander, seconds: float = 5.0) -> np.ndarray:
    for _ in range(round(seconds / c.period)):
        c.step()
    return c.position


def test_the_tip_target_moves_a_third_of_the_master_and_settles_there() -> None:
    c = commander()
    c.move_master([0.009, -0.006, 0.003])
    np.testing.assert_allclose(c.raw - TIP, [0.003, -0.002, 0.001], rtol=0, atol=1e-15)
    np.testing.assert_allclose(settle(c), c.raw, rtol=0, atol=1e-9)


def test_with_the_clutch_out_the_master_moves_alone_and_engaging_does_not_jump() -> None:
    c = commander()
    c.set_clutch(False)
    c.move_master([0.05, 0.05, 0.0])
    np.testing.assert_array_equal(c.raw, TIP)
    c.set_clutch(True)
    np.testing.assert_array_equal(c.raw, TIP)
    c.nudge([0.003, 0.0, 0.0])
    np.testing.assert_allclose(c.raw - TIP, [0.001, 0.0, 0.0], rtol=0, atol=1e-15)


def test_the_target_stays_inside_the_body_limits() -> None:
    c = commander(min_depth=0.005)
    c.move_master([0.0, 0.0, 3 * 0.2])  # 0.2 m up: far above the port plane
    assert c.raw[2] == pytest.approx(1.0 - 0.005, abs=1e-12)
    assert c.limited
    c.move_master([0.0, 0.0, -3 * 0.5])  # 0.5 m down: deeper than the insertable 0.3 m
    assert np.linalg.norm(c.raw - X_WF[:3, 3]) == pytest.approx(0.3, abs=1e-12)


def test_the_tremor_filter_is_a_critically_damped_third_order_low_pass() -> None:
    # Steady-state gain of a 10 Hz master sine: |H| = (1 + (f / fc)^2)^(-3/2) for a triple pole.
    fc, f, amplitude = 2.0, 10.0, 0.003
    c = commander(tremor_hz=fc, max_speed=1.0, max_acceleration=10.0, max_jerk=1e3, scale=1.0)
    out = []
    for k in range(6000):
        c.move_master([amplitude * np.sin(2 * np.pi * f * k * c.period), 0.0, 0.0])
        c.step()
        out.append(c.smoothed[0] - TIP[0])
    gain = (np.max(out[3000:]) - np.min(out[3000:])) / (2 * amplitude)
    assert gain == pytest.approx((1 + (f / fc) ** 2) ** -1.5, rel=0.05)  # about 1/133


def test_the_target_keeps_its_speed_acceleration_and_jerk_limits() -> None:
    c = commander(max_speed=0.01, max_acceleration=0.004, max_jerk=0.5, scale=1.0)
    c.move_master([0.0, 0.05, -0.02])
    v, a = [], []
    for _ in range(12000):
        c.step()
        v.append(c.velocity.copy())
        a.append(c.acceleration.copy())
    assert np.abs(v).max() <= 0.01 + 1e-9
    assert np.abs(a).max() <= 0.004 + 1e-9
    assert np.abs(np.diff(a, axis=0)).max() / c.period <= 0.5 + 1e-6
    np.testing.assert_allclose(c.position, c.raw, rtol=0, atol=1e-7)  # and gets there


def test_the_cli_defaults_are_the_teleops() -> None:
    from trocar.cli.view import teleop

    defaults = TeleopOptions()
    for command in (bench_teleop, teleop):
        parameters = inspect.signature(command).parameters
        for name in ("tremor_hz", "max_acceleration", "max_jerk"):
            assert parameters[name].default == getattr(defaults, name), (command, name)
    assert inspect.signature(teleop).parameters["scale"].default == defaults.scale


def test_bad_options_name_the_field() -> None:
    with pytest.raises(TrocarError, match="scale"):
        TeleopOptions(scale=0.0)
    with pytest.raises(TrocarError, match="tremor_hz"):
        TeleopOptions(tremor_hz=float("nan"))


def test_the_trace_measures_the_shafts_sideways_move_in_the_hand() -> None:
    from types import SimpleNamespace

    from trocar.teleop.latency import TipTrace

    # The shaft in the flange frame: its tip at p_E, its direction a_E (along flange x).
    p_E, a_E = np.array([0.0, 0.02, 0.3]), np.array([1.0, 0.0, 0.0])

    def sample(q: np.ndarray, shift: np.ndarray) -> SimpleNamespace:
        X_WE = fk(q)
        tip = X_WE[:3, :3] @ (p_E + shift) + X_WE[:3, 3]
        return SimpleNamespace(t=0.0, tip=tip, axis=X_WE[:3, :3] @ a_E, q=q)

    q0 = np.array([0.1, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0])
    trace = TipTrace(np.array([0.4, 0.1, 0.9]), X_WB=np.eye(4))
    for q in (q0, q0 + 0.05, q0 - 0.03):  # the arm moves, the instrument rigid in the hand
        trace.check(0, sample(q, np.zeros(3)), None)
    assert trace.give(0).max() < 1e-12
    # 3 mm of slip along the shaft and 5 um sideways: only the sideways part counts.
    trace.check(0, sample(q0, np.array([0.003, 0.0, 5e-6])), None)
    assert trace.give(0)[-1] == pytest.approx(5e-6, rel=1e-6)
    assert trace.give(3).tolist() == [0.0]  # from the last row on: nothing moved


@pytest.fixture(scope="module")
def session() -> TeleopSession:
    s = TeleopSession(load_scenario(resolve_scenario("rp3b")))
    assert s.start(), [(o.name, o.status, o.reason) for o in s.outcomes]
    return s


def e_rcm(session: TeleopSession, first: int) -> np.ndarray:
    """The true RCM error [m] of every tick logged since log ``first`` (the simulated shaft)."""
    tips = np.concatenate([np.asarray(log["tip"]) for log in session.logs[first:]])
    axes = np.concatenate([np.asarray(log["axis"]) for log in session.logs[first:]])
    return np.asarray(rcm_error(session.fulcrum, tips, axes))


def test_scripted_commands_move_the_tip_as_commanded_scaled_under_the_rcm(
    session: TeleopSession,
) -> None:
    first = len(session.logs)
    start = session.run(0.3).tip.copy()
    session.nudge([0.009, 0.0, 0.0])  # the master 9 mm along x: the tip 3 mm
    after_x = session.run(3.5).tip.copy()
    np.testing.assert_allclose(after_x - start, [0.003, 0.0, 0.0], rtol=0, atol=3e-5)
    session.command_tip([0.0, 0.002, -0.002])
    after_yz = session.run(3.5).tip.copy()
    np.testing.assert_allclose(after_yz - after_x, [0.0, 0.002, -0.002], rtol=0, atol=3e-5)
    errors = e_rcm(session, first)
    assert errors.size >= 7300
    assert errors.max() <= 1e-6  # the shaft stays within 1 um of the trocar point


def test_the_pivot_ik_puts_the_tip_on_target_with_the_shaft_through_the_port(
    session: TeleopSession,
) -> None:
    controller = session.controller
    assert controller is not None
    setup = controller.setup
    target = controller.target + np.array([0.004, -0.003, -0.005])
    solved = pivot_ik(setup, controller.R_WT, target, controller.psi, controller.gc)
    assert solved is not None
    X_WT = setup.X_WB @ fk(solved[0]) @ setup.X_ET
    np.testing.assert_allclose(X_WT[:3, 3], target, rtol=0, atol=1e-9)
    assert float(rcm_error(setup.X_WF[:3, 3], X_WT[:3, 3], X_WT[:3, 2])) < 1e-9


def test_the_latency_of_a_press_is_the_commanders_plus_the_arms_tracking_lag(
    session: TeleopSession,
) -> None:
    from dataclasses import replace

    from trocar.teleop.latency import THRESHOLD, TipTrace, api_trials

    step = 1e-3
    # Independently: a fresh commander with the session's options, stepped alone (1 ms ticks)
    # until its target has covered THRESHOLD of a 1 mm step along +x and along -x.
    alone = TipCommander(X_WF, TIP, max_insertion=0.3, options=session.options)
    alone.nudge([step / session.options.scale, 0.0, 0.0])
    n = next(k for k in range(1, 5000) if alone.step()[0] - TIP[0] >= THRESHOLD * step)
    before = session.physics
    trace = TipTrace(session.fulcrum)
    session.physics = replace(before, monitors=(*before.monitors, trace))
    try:
        session.run(0.5)  # at rest before the first press
        first = len(session.logs)
        rows = api_trials(session, trace, 2, step)
    finally:
        session.physics = before
    for i, row in enumerate(rows):  # each press's largest RCM error, from the logged shaft
        log = session.logs[first + i]
        errors = rcm_error(session.fulcrum, np.asarray(log["tip"]), np.asarray(log["axis"]))
        assert row["e_rcm_max_m"] == pytest.approx(float(np.max(errors)), rel=1e-12)
    for row in rows:
        assert row["reference"] == pytest.approx(n * 1e-3, abs=1.5e-3)  # the same shaping
        assert row["onset"] < row["tip"]
        lag = row["tip"] - row["reference"]
        assert -2e-3 <= lag <= 30e-3  # the arm follows its reference within a few ticks
    assert max(trace.e_rcm) <= 1e-6
    t = np.array(trace.t)
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=0, atol=1e-9)  # every tick traced


def test_the_teleop_page_buttons_and_handle_move_the_tip_target(session: TeleopSession) -> None:
    from trocar.viewer.teleop_page import NUDGE_M, TeleopPage

    page = TeleopPage(session, port=0)
    try:
        assert page.server.get_host() == "127.0.0.1"
        commander = session.commander
        assert commander is not None
        before = commander.raw.copy()
        page.press("+x")
        np.testing.assert_allclose(commander.raw - before, [NUDGE_M / 3, 0, 0], atol=1e-12)
        page.master.position = np.asarray(page.master.position) + np.array([0.0, 0.0, -0.003])
        page._dragged()
        np.testing.assert_allclose(commander.raw - before, [NUDGE_M / 3, 0, -0.001], atol=1e-12)
        start = session.sample.tip.copy() if session.sample is not None else None
        session.run(3.5)
        page.redraw()
        assert start is not None
        assert session.sample is not None
        np.testing.assert_allclose(session.sample.tip - start, [0.001, 0, -0.001], atol=3e-5)
        assert "e_rcm" in page.readout.content
    finally:
        page.server.stop()


def test_the_teleop_page_in_a_browser_moves_the_tip_when_its_button_is_clicked(
    session: TeleopSession,
) -> None:
    from browser import Page, chromium
    from trocar.viewer.teleop_page import NUDGE_M, TeleopPage

    chromium()
    page = TeleopPage(session, port=0)
    try:
        commander = session.commander
        assert commander is not None
        assert session.sample is not None
        before, start = commander.raw.copy(), session.sample.tip.copy()
        with Page() as browser:
            browser.open(page.url)
            browser.click_button("+x")  # the mouse, in Chromium: over the websocket to the page
            deadline = time.monotonic() + 30.0
            while np.array_equal(commander.raw, before) and time.monotonic() < deadline:
                time.sleep(0.05)
        step = NUDGE_M * session.options.scale  # the master 3 mm: the tip target 1 mm
        np.testing.assert_allclose(commander.raw - before, [step, 0.0, 0.0], rtol=0, atol=1e-12)
        first = len(session.logs)
        session.run(3.5)
        assert session.sample is not None
        np.testing.assert_allclose(session.sample.tip - start, [step, 0, 0], rtol=0, atol=3e-5)
        assert e_rcm(session, first).max() <= 1e-6
    finally:
        page.server.stop()


def test_finishing_retracts_and_writes_a_run_the_viewer_replays(
    session: TeleopSession, tmp_path: Path
) -> None:
    run_dir, summary = session.finish(tmp_path / "teleop")
    names = [row["name"] for row in summary["phases"]]
    assert names[-2:] == ["pivot", "retraction"]
    assert all(row["status"] == "success" for row in summary["phases"])
    log = load_replay(run_dir)
    assert log.instrument_qpos is not None
    out = (log.tip[-1] - session.fulcrum) @ np.asarray(session.scenario.port.X_WF)[:3, 2]
    assert out > 0.0  # the tip is back above the port plane


TIGHT = """
name = "teleop-tight"
[safety]
rcm_max = 3e-8
"""


def test_a_safety_trip_stops_the_session_and_finish_retracts_as_an_abort(tmp_path: Path) -> None:

    s = TeleopSession(scenario_from_text(TIGHT))
    assert s.start(), [(o.name, o.status, o.reason) for o in s.outcomes]
    assert s.safety is not None
    s.command_tip([0.003, 0.0, 0.0])  # moving the tip takes the shaft 0.11 um off the port
    s.run(3.0)
    trip = s.safety.trip
    assert trip is not None, "the 0.03 um limit must trip while the tip moves"
    assert trip.monitor == "rcm_max"
    assert trip.value > trip.limit == 3e-8
    assert s.stop_reason
    with pytest.raises(TrocarError, match="stopped"):
        s.run(0.1)
    run_dir, summary = s.finish(tmp_path / "tight")
    assert summary["status"] == "aborted"
    assert summary["abort"]["monitor"] == "rcm_max"
    rows = {row["name"]: row for row in summary["phases"]}
    assert rows["pivot"]["status"] == "aborted"
    assert rows["safety_retraction"]["status"] == "success"
    assert summary["abort"]["retraction_wall_force_max_n"] < 2.0
    assert summary["abort"]["tip_out"] is True
    retraction = rows["safety_retraction"]
    log = load_replay(run_dir)
    end = int(np.searchsorted(log.t, retraction["start_s"] + retraction["duration_s"])) - 1
    out = (log.tip[end] - s.fulcrum) @ np.asarray(s.scenario.port.X_WF)[:3, 2]
    assert out > 0.0  # the tip is out of the port when the retraction ends


TRIPS_IN_INSERTION = """
name = "teleop-insertion-trip"
[safety]
wall_force_max = 5e-7
"""


def test_the_safety_monitor_watches_the_automatic_insertion_and_retracts_on_a_trip() -> None:
    # The automatic insertion of rp3b pushes the wall with up to ~2.3e-6 N: a 5e-7 N limit trips.
    s = TeleopSession(scenario_from_text(TRIPS_IN_INSERTION))
    assert not s.start()
    assert s.safety is not None
    trip = s.safety.trip
    assert trip is not None
    assert trip.monitor == "wall_force_max"
    assert trip.phase == "insertion"
    assert trip.value > trip.limit == 5e-7
    assert trip.wall_force_n == pytest.approx(trip.value, rel=1e-12)  # the simulated force
    rows = [(o.name, o.status) for o in s.outcomes]
    stopped = next(o for o in s.outcomes if o.status != "success")  # the entry, cut short
    assert stopped.name in ("entry", "approach", "insertion"), rows
    assert ("safety_retraction", "success") in rows, rows  # the safety retraction ran
    with pytest.raises(TrocarError, match="start failed"):
        s.run(0.1)  # the surgeon never takes over
