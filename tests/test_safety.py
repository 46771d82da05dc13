"""The safety monitor's checks, the fault injector, fulcrum tracking and the retraction profile."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from trocar.control.rcm_loop import RcmLoop, RcmLoopOptions
from trocar.robots import iiwa14
from trocar.scenario import ScenarioError
from trocar.scenario.loader import scenario_from_text
from trocar.scenario.safety import SafetySpec
from trocar.sim.faults import FaultInjector, TrackerModel, Window
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.task.retract import depth_profile, profile_duration
from trocar.task.safety import SafetyMonitor

FULCRUM = np.array([0.5, 0.0, 1.4])
NORMAL = np.array([0.0, 0.0, 1.0])


def sample(
    t: float = 0.0, *, offset: float = 0.0, depth: float = 0.1, **changes: object
) -> WorldSample:
    """The shaft along -z with its line ``offset`` from the fulcrum along x, tip ``depth`` in."""
    tip = FULCRUM + np.array([offset, 0.0, -depth])
    s = WorldSample(
        t=t,
        q=np.array([0.0, 0.5, 0.0, 1.0, 0.0, -1.0, 0.0]),
        qd=np.zeros(7),
        hand_qpos=np.zeros(8),
        tip=tip,
        axis=np.array([0.0, 0.0, -1.0]),
        flange=tip + np.array([0.0, 0.0, 0.4]),
        R_WT=np.eye(3),
        X_WI=np.eye(4),
        wall_force=500.0 * offset,
        wall_active=True,
        rim_force=0.0,
        slip_m=0.0,
        slip_rad=0.0,
        tactile=np.zeros(96),
    )
    return replace(s, **changes)  # type: ignore[arg-type]


def command(phase: str = "pivot", **changes: object) -> Command:
    c = Command(
        tau=np.zeros(7),
        hand=np.zeros(4),
        phase=phase,
        q_ref=np.zeros(7),
        tip_ref=FULCRUM + np.array([0.0, 0.0, -0.1]),
        q_error_max=0.0,
    )
    return replace(c, **changes)  # type: ignore[arg-type]


def monitor(**limits: float) -> SafetyMonitor:
    return SafetyMonitor(SafetySpec(**limits), fulcrum=FULCRUM, normal=NORMAL)  # type: ignore[arg-type]


def test_a_nominal_tick_in_the_port_does_not_trip() -> None:
    m = monitor()
    for k in range(50):
        assert m.check(k, sample(k * 1e-3, offset=0.5e-3), command()) is None
    assert m.trip is None


@pytest.mark.parametrize(
    ("name", "tick", "value"),
    [
        ("rcm_max", sample(offset=1.5e-3), 1.5e-3),
        ("wall_force_max", sample(offset=0.5e-3, wall_force=2.5), 2.5),
        ("rim_force_max", sample(rim_force=25.0), 25.0),
        ("path_max_m", sample(tip=FULCRUM + np.array([0.0, 0.0, -0.115])), 0.015),
    ],
)
def test_each_in_port_check_trips_with_its_measured_value(
    name: str, tick: WorldSample, value: float
) -> None:
    m = monitor()
    reason = m.check(1, tick, command())
    assert m.trip is not None, reason
    assert m.trip.monitor == name
    assert m.trip.value == pytest.approx(value, rel=1e-9)
    assert m.trip.phase == "pivot"


def test_in_port_checks_wait_for_the_tip_to_be_in_the_port() -> None:
    m = monitor()
    assert m.check(1, sample(offset=5e-3, depth=0.005), command()) is None  # entering
    assert m.check(2, sample(offset=5e-3), command("transport")) is None  # not an RCM phase
    assert m.check(3, sample(offset=5e-3), command()) is not None


def test_the_true_trocar_point_moves_with_the_patient() -> None:
    moved = sample(offset=3e-3, patient_offset=np.array([3e-3, 0.0, 0.0]))
    assert monitor().check(1, moved, command()) is None
    assert monitor().check(1, sample(offset=3e-3), command()) is not None


def test_nan_joint_margin_saturation_and_tracker_loss_trip_anywhere() -> None:
    nan = sample(qd=np.array([0.0, np.nan, 0, 0, 0, 0, 0]))
    assert "nan" in (monitor().check(1, nan, command("transport")) or "")
    q = np.array(iiwa14.Q_MAX) - np.deg2rad(0.2)
    m = monitor(joint_margin_deg=0.5)
    m.check(1, sample(q=q), command("transport"))
    assert m.trip is not None
    assert m.trip.monitor == "joint_margin_deg"
    assert m.trip.value == pytest.approx(0.3)
    m = monitor(saturation_max_s=0.01)
    trips = [m.check(k, sample(), command("transport", saturated=True)) for k in range(1, 20)]
    assert trips.index(next(t for t in trips if t)) == 10  # the 11th saturated tick > 10 ms
    m = monitor(tracker_lost_max_s=0.005)
    trips = [m.check(k, sample(tracker_ok=False), command("transport")) for k in range(1, 20)]
    assert trips.index(next(t for t in trips if t)) == 5


def test_the_scenario_tables_default_off_and_name_bad_keys() -> None:
    s = scenario_from_text('name = "x"')
    assert s.faults.active == ()
    assert s.safety.enabled
    assert s.safety.rcm_max == 1e-3
    text = 'name = "x"\n[faults.fulcrum_shift]\ntime_s = 1.0\noffset_m = [0.0, 0.002, 0.0]\n'
    s = scenario_from_text(text)
    assert s.faults.active == ("fulcrum_shift",)
    assert s.faults.fulcrum_shift is not None
    assert s.faults.fulcrum_shift.phase == "pivot"
    assert s.faults.fulcrum_shift.ramp_s == 0.2
    assert scenario_from_text(s.to_toml()) == s
    with pytest.raises(ScenarioError, match=r"faults\.breathing\.amplitude"):
        scenario_from_text('name = "x"\n[faults.breathing]\namplitude = 1\n')
    with pytest.raises(ScenarioError, match=r"faults\.tracker\.rate_hz"):
        scenario_from_text('name = "x"\n[faults.tracker]\nrate_hz = 0\n')
    with pytest.raises(ScenarioError, match="camera_dropout"):
        scenario_from_text('name = "x"\n[faults.camera]\n')


def pose(t: float) -> np.ndarray:
    X = np.eye(4)
    X[0, 3] = t  # the true pose moves 1 m/s along x: its position is its time stamp
    return X


def test_the_tracker_samples_at_its_rate_and_delivers_after_its_latency() -> None:
    f = FaultInjector(seed=1, tracker=TrackerModel(rate_hz=50.0, latency_s=0.03))
    seen = [f.track(k * 1e-3, pose(k * 1e-3))[0][0, 3] for k in range(200)]
    stamps = np.array(seen[40:])
    t = np.arange(40, 200) * 1e-3
    assert np.all(t - stamps >= 0.03 - 1e-9)
    assert np.all(t - stamps <= 0.03 + 0.02 + 1e-9)
    assert set(np.round(np.diff(np.unique(stamps)), 6)) == {0.02}
    for k in range(200, 300):  # the age is the time since the delivered pose was measured
        X, ok, age = f.track(k * 1e-3, pose(k * 1e-3))
        assert ok
        assert age == pytest.approx(k * 1e-3 - X[0, 3], abs=1e-12)


def test_a_dropout_holds_the_last_pose_and_says_the_tracker_is_lost() -> None:
    f = FaultInjector(seed=1, dropout=Window("pivot", 0.01, 0.005))
    f.check(0, sample(t=0.001), command("pivot"))  # the pivot started at t = 0
    out = [f.track(k * 1e-3, pose(k * 1e-3)) for k in range(1, 20)]
    lost = [k + 1 for k, (_, ok, _) in enumerate(out) if not ok]
    assert lost == [10, 11, 12, 13, 14]
    assert [out[k - 1][0][0, 3] for k in lost] == [pytest.approx(0.009)] * 5


def test_tracker_noise_has_its_deviation_and_repeats_with_the_seed() -> None:
    def draws(seed: int) -> np.ndarray:
        f = FaultInjector(seed=seed, tracker=TrackerModel(position_std=1e-3))
        return np.array([f.track(k * 1e-3, np.eye(4))[0][:3, 3] for k in range(4000)])

    a = draws(3)
    assert np.array_equal(a, draws(3))
    assert not np.array_equal(a, draws(4))
    assert np.std(a) == pytest.approx(1e-3, rel=0.05)


def test_the_patient_shift_ramps_in_and_breathing_is_a_sine() -> None:
    f = FaultInjector(
        seed=0,
        shift=Window("pivot", 0.5, 0.2),
        shift_offset=np.array([0.0, 0.004, 0.0]),
        breathing=(0.005, 0.25, np.array([0.0, 0.0, 1.0])),
    )
    f.check(0, sample(t=10.001), command("pivot"))
    assert f.patient_offset(10.0)[1] == 0.0
    assert f.patient_offset(10.6)[1] == pytest.approx(0.002)  # half way: smoothstep 1/2
    assert f.patient_offset(10.7)[1] == pytest.approx(0.004)
    assert f.patient_offset(11.0)[2] == pytest.approx(0.005 * np.sin(2 * np.pi * 0.25 * 11.0))


def test_fulcrum_tracking_from_the_wall_force_follows_a_moving_point() -> None:
    """The wall force f = lambda (O - c) at the shaft's crossing c gives O back, every update.

    Up to a shift along the shaft, which the in-plane force cannot see and the RCM error does not
    depend on: the estimate is checked across the shaft.
    """
    k_wall, normal = 500.0, np.array([0.0, 0.3, 1.0]) / np.hypot(0.3, 1.0)
    options = RcmLoopOptions(
        enabled=False, fulcrum_source="wall_force", wall_normal=(0.0, 0.3, 1.0)
    )
    loop = RcmLoop(X_WB=np.eye(4), X_ET=np.eye(4), fulcrum=FULCRUM, options=options)
    errors = []
    for k in range(400):
        t = k * 1e-3
        true = FULCRUM + 0.005 * np.sin(2 * np.pi * 0.25 * t * 10) * np.array([0.2, 0.4, 1.0])
        x = np.array([0.1, -0.2, -1.0]) / np.linalg.norm([0.1, -0.2, -1.0])
        p = FULCRUM + np.array([0.001, -0.002, 0.0]) - 0.2 * x  # a shaft about 2 mm off
        crossing = p + ((true - p) @ normal) / (x @ normal) * x
        step = loop.step(
            np.zeros(7),
            psi=0.0,
            gc=np.ones(3),
            axis_point=p,
            axis_direction=x,
            wall_force=k_wall * (true - crossing),
        )
        if step.updated:
            across = (np.eye(3) - np.outer(x, x)) @ (step.fulcrum - true)
            errors.append(np.linalg.norm(across))
            assert step.e_rcm == pytest.approx(
                np.linalg.norm((np.eye(3) - np.outer(x, x)) @ (true - p)), abs=1e-12
            )
    assert max(errors) < 1e-12


def test_the_retraction_profile_reaches_its_end_within_its_speed() -> None:
    duration = profile_duration(0.1, -0.02, 0.02)
    t = np.arange(0.0, duration + 0.01, 1e-3)
    s = np.array([depth_profile(0.1, -0.02, 0.02, x) for x in t])
    assert s[0] == 0.1
    assert s[-1] == pytest.approx(-0.02, abs=1e-12)
    assert np.max(np.abs(np.diff(s))) / 1e-3 <= 0.02 + 1e-9
    assert np.all(np.diff(s) <= 1e-15)


def test_the_faults_benchmark_classifies_each_outcome() -> None:
    from trocar.bench.faults import CASES, classify

    scenario = scenario_from_text('name = "x"')
    job = {"type": "impulse", "size": "large", "seed": 0, "tables": CASES["impulse"]["large"]}
    n = 100
    phase = np.array(["transport"] * 20 + ["pivot"] * 60 + ["still"] * 20)
    ts = {"phase": phase, "t": np.arange(n) * 0.01, "e_rcm": np.full(n, 1e-6)}
    ts |= {"wall_force": np.full(n, 0.01), "tip_x": np.zeros(n), "tip_y": np.zeros(n)}
    ts |= {"tip_z": np.zeros(n), **{f"q{j}": np.zeros(n) for j in range(1, 8)}}
    ok = classify({"status": "success"}, ts, scenario, job)
    assert ok["outcome"] == "survived"
    assert ok["max_rcm_error_m"] == 1e-6
    late = dict(ts, e_rcm=np.where(ts["t"] > 0.75, 2e-3, 1e-6))  # after the fault at 0.2 + 0.5 s
    assert classify({"status": "success"}, late, scenario, job)["outcome"] == "unsafe"
    early = dict(ts, e_rcm=np.where(ts["t"] < 0.65, 2e-3, 1e-6) * (phase != "transport"))
    assert classify({"status": "success"}, early, scenario, job)["max_rcm_error_m"] == 1e-6
    abort = {"retraction_status": "success", "tip_out": True, "retraction_wall_force_max_n": 0.7}
    safe = classify({"status": "aborted", "abort": abort}, ts, scenario, job)
    assert safe["outcome"] == "aborted_safely"
    hard = {**abort, "retraction_wall_force_max_n": 2.5}
    assert classify({"status": "aborted", "abort": hard}, ts, scenario, job)["outcome"] == "unsafe"
    nan = dict(ts, q3=np.where(ts["t"] > 0.5, np.nan, 0.0))
    assert classify({"status": "success"}, nan, scenario, job)["outcome"] == "nan"


def test_the_faults_benchmark_judges_the_limits_in_the_port_as_the_monitor_does() -> None:
    """An RCM error above 1 mm with the tip 5 mm past the wall (the entry, where the monitor does
    not check) is not unsafe; the same error 2 cm deep is."""
    from trocar.bench.faults import CASES, classify

    scenario = scenario_from_text('name = "x"')
    X_WF = np.asarray(scenario.port.X_WF)
    job = {"type": "breathing", "size": "large", "seed": 0, "tables": CASES["breathing"]["large"]}
    n = 100
    phase = np.array(["insertion"] * 50 + ["pivot"] * 50)
    ts = {"phase": phase, "t": np.arange(n) * 0.01, "wall_force": np.full(n, 0.01)}
    ts |= {f"q{j}": np.zeros(n) for j in range(1, 8)}
    for depth, expected in ((0.005, "survived"), (0.02, "unsafe")):
        tip = X_WF[:3, 3] - depth * X_WF[:3, 2]
        rows = dict(ts, e_rcm=np.where(phase == "insertion", 2e-3, 1e-6))
        rows |= {f"tip_{c}": np.full(n, tip[i]) for i, c in enumerate("xyz")}
        rows |= {f"fulcrum_{c}": np.full(n, X_WF[i, 3]) for i, c in enumerate("xyz")}
        assert classify({"status": "success"}, rows, scenario, job)["outcome"] == expected
