"""The adaptive RCM loop (paper Fig. 9) in closed loop with a kinematic plant and a grasp error."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from trocar.control.rcm_loop import RcmGains, RcmLoop, RcmLoopOptions
from trocar.errors import TrocarError
from trocar.geometry.se3 import make_pose
from trocar.geometry.so3 import axis_angle
from trocar.kinematics import fk
from trocar.planning.pivot_task import plan_pivot_task
from trocar.rcm.metrics import rcm_error, rcm_error_vector
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import JointPath, PortSetup
from trocar.robots import scene
from trocar.scenario import load_scenario, resolve_scenario
from trocar.task.plans import task_limits

X_WB = np.asarray(scene.X_WB)
#: Proportional-integral gains for the rigid kinematic plant of these tests (the defaults are the
#: integral-only values the torque-controlled arm with a compliant grasp runs with).
GAINS = RcmGains(kp=0.2, ki=40.0, max_correction=0.01)
#: The loop on a rigid kinematic plant: those gains, a 20 mm lever, the planner's X_ET, every
#: tick's reference solved on its own.
KINEMATIC: dict[str, object] = {
    "gains": GAINS,
    "lever": 0.02,
    "tool_bandwidth": 0.0,
    "hold_offset": False,
}
PERIOD = 0.01  # the default outer-loop period [s] (10 ticks of 1 ms)
#: The grasp error: the true tip frame in the assumed one, 1 mm sideways and 1 deg of tilt.
GRASP_ERROR = make_pose(
    axis_angle(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0), np.deg2rad(1.0)),
    np.array([0.001, 0.0, 0.0]),
)


@pytest.fixture(scope="module")
def task() -> tuple[dict[str, JointPath], np.ndarray, np.ndarray]:
    scenario = load_scenario(resolve_scenario("rp3b"))
    setup = PortSetup(scenario.port.X_WF, X_WB, scenario.instrument.X_ET)
    plan = plan_pivot_task(
        setup,
        ToolMotion(scenario.path),
        np.asarray(scenario.motion.start_q),
        task_limits(scenario),
        scenario.planner.options(),
    )
    assert plan.success
    return plan.joint_paths, np.asarray(scenario.port.X_WF), np.asarray(scenario.instrument.X_ET)


def real_tool(q: np.ndarray, X_ET: np.ndarray) -> np.ndarray:
    """Kinematic plant: the arm reaches q exactly; the hand holds the tool with the grasp error."""
    return np.asarray(X_WB @ fk(q) @ X_ET @ GRASP_ERROR)


def loop_for(X_WF: np.ndarray, X_ET: np.ndarray, **options: object) -> RcmLoop:
    chosen = RcmLoopOptions(**{**KINEMATIC, **options})  # type: ignore[arg-type]
    return RcmLoop(X_WB=X_WB, X_ET=X_ET, fulcrum=X_WF[:3, 3], options=chosen)


def run_static(loop: RcmLoop, path: JointPath, X_ET: np.ndarray, updates: int) -> list[float]:
    """Hold one planned pose (mid-pivot) and return the measured e_rcm of each update."""
    k = len(path.q) // 2
    q_actual = path.q[k]
    errors = []
    for _ in range(updates * loop.decimation):
        X = real_tool(q_actual, X_ET)
        out = loop.step(
            path.q[k], psi=path.psi[k], gc=path.gc, axis_point=X[:3, 3], axis_direction=X[:3, 2]
        )
        if out.updated:
            errors.append(out.e_rcm)
        q_actual = out.q
    return errors


def test_gains_kp_02_ki_40_decay_tenfold_in_about_six_updates() -> None:
    poles = np.sort(GAINS.poles(PERIOD).real)
    np.testing.assert_allclose(poles, [-0.2899, 0.6899], atol=1e-4)
    assert GAINS.decay(PERIOD) ** 6.2 == pytest.approx(0.1, abs=0.002)


def test_the_default_gains_are_a_pure_integral_with_one_pole_at_09() -> None:
    # z^2 - (1 - ki T) z = 0 with ki = 10/s, T = 10 ms: poles 0.9 and 0.
    np.testing.assert_allclose(np.sort(RcmGains().poles(PERIOD).real), [0.0, 0.9], atol=1e-12)
    assert RcmLoopOptions().period_s == pytest.approx(PERIOD)


def test_switched_off_the_loop_returns_the_plan_and_only_logs_the_error(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    loop = loop_for(X_WF, X_ET, enabled=False)
    for k in range(0, len(path.q), 7):
        X = real_tool(path.q[k], X_ET)
        out = loop.step(
            path.q[k], psi=path.psi[k], gc=path.gc, axis_point=X[:3, 3], axis_direction=X[:3, 2]
        )
        assert np.array_equal(out.q, path.q[k])
        assert np.array_equal(out.correction, np.zeros(3))
        if out.updated:
            assert out.e_rcm == pytest.approx(float(rcm_error(X_WF[:3, 3], X[:3, 3], X[:3, 2])))
    assert out.e_rcm > 1e-3  # the grasp error alone puts the shaft mm beside the port


def test_a_grasp_error_is_driven_to_zero_at_the_rate_the_gains_predict(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    errors = np.array(run_static(loop_for(X_WF, X_ET), paths["pivot"], X_ET, updates=80))
    assert errors[0] > 1e-3
    assert errors[-1] < 1e-9
    ratios = errors[16:40] / errors[15:39]  # once the fast pole (-0.29) has died out
    np.testing.assert_allclose(ratios, GAINS.decay(PERIOD), rtol=2e-3)


def test_along_the_moving_pivot_the_shaft_stays_on_the_port_and_the_tip_on_its_path(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    loop = loop_for(X_WF, X_ET)
    spline = CubicHermiteSpline(path.sigma, path.q, path.dq_dsigma, axis=0)
    sigma = np.linspace(0.0, path.length, round(path.length / 0.02 / 1e-3))  # 20 mm/s at 1 kHz
    q_plan = spline(sigma)
    psi = np.interp(sigma, path.sigma, path.psi)
    q_actual = q_plan[0]
    e_rcm, tip_error = [], []
    for k in range(len(sigma)):
        X = real_tool(q_actual, X_ET)
        e_rcm.append(float(rcm_error(X_WF[:3, 3], X[:3, 3], X[:3, 2])))
        planned_tip = (X_WB @ fk(q_plan[k]) @ X_ET)[:3, 3]
        out = loop.step(
            q_plan[k], psi=psi[k], gc=path.gc, axis_point=X[:3, 3], axis_direction=X[:3, 2]
        )
        assert out.success
        commanded_tip = (X_WB @ fk(out.q) @ X_ET)[:3, 3]
        # The tip is 0.1 m past the fulcrum (> lever): the correction turns about the tip.
        assert np.linalg.norm(commanded_tip - planned_tip) < 1e-9
        tip_error.append(float(np.linalg.norm(real_tool(out.q, X_ET)[:3, 3] - planned_tip)))
        q_actual = out.q
    e = np.array(e_rcm)
    settled = sigma > 0.3 * 0.02  # after 0.3 s
    assert e[0] > 1e-3
    assert e[settled].max() < 2e-5  # the integral lags the slowly turning grasp error
    # The real tip is off by exactly the grasp's tip offset, correction or not.
    np.testing.assert_allclose(tip_error, np.linalg.norm(GRASP_ERROR[:3, 3]), atol=1e-9)


def test_holding_the_offset_matches_per_tick_ik_at_the_updates_and_keeps_the_rcm(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    spline = CubicHermiteSpline(path.sigma, path.q, path.dq_dsigma, axis=0)
    sigma = np.linspace(0.0, path.length, round(path.length / 0.02 / 1e-3))  # 20 mm/s at 1 kHz
    q_plan = spline(sigma)
    psi = np.interp(sigma, path.sigma, path.psi)
    held, exact = loop_for(X_WF, X_ET, hold_offset=True), loop_for(X_WF, X_ET)
    q_actual = q_plan[0]
    gaps, offsets, e_rcm = [], [], []
    for k in range(len(sigma)):
        X = real_tool(q_actual, X_ET)
        e_rcm.append(float(rcm_error(X_WF[:3, 3], X[:3, 3], X[:3, 2])))
        measured = {"axis_point": X[:3, 3], "axis_direction": X[:3, 2]}
        a = held.step(q_plan[k], psi=psi[k], gc=path.gc, **measured)
        b = exact.step(q_plan[k], psi=psi[k], gc=path.gc, **measured)
        assert a.success
        np.testing.assert_array_equal(a.correction, b.correction)  # the same PI law
        if a.updated:
            np.testing.assert_allclose(a.q, b.q, atol=1e-12)
        gaps.append(float(np.abs(a.q - b.q).max()))
        offsets.append(float(np.abs(a.q - q_plan[k]).max()))
        q_actual = a.q
    # Between updates the held offset differs from a fresh solve by the offset times the plan's
    # progress over the lever (20 um per tick over ~0.1 m): measured 0.9 % of the offset here,
    # where a 1 mm, 1 deg grasp error makes the offset large.
    assert 0.0 < max(gaps) < 0.02 * max(offsets)
    settled = sigma > 0.3 * 0.02  # after 0.3 s, as with a solve every tick
    assert np.array(e_rcm)[settled].max() < 2e-5


def test_near_the_fulcrum_the_tip_moves_within_the_documented_bound(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["insertion"]
    loop = loop_for(X_WF, X_ET, decimation=1)
    O_F = X_WF[:3, 3]
    q_actual = path.q[0]
    moved = []
    for k in range(len(path.q)):
        X = real_tool(q_actual, X_ET)
        out = loop.step(
            path.q[k], psi=path.psi[k], gc=path.gc, axis_point=X[:3, 3], axis_direction=X[:3, 2]
        )
        planned = X_WB @ fk(path.q[k]) @ X_ET
        tip, d = planned[:3, 3], planned[:3, 2]
        h = float((tip - O_F) @ d)
        c = tip + max(loop.lever - h, 0.0) * d
        a = O_F + out.correction
        theta = np.arccos(np.clip(unit(O_F - c) @ unit(a - c), -1.0, 1.0))
        shift = float(np.linalg.norm((X_WB @ fk(out.q) @ X_ET)[:3, 3] - tip))
        assert shift == pytest.approx(2.0 * max(loop.lever - h, 0.0) * np.sin(theta / 2), abs=1e-9)
        moved.append(shift)
        q_actual = out.q
    assert max(moved) > 1e-4  # the insertion does exercise the shallow case


def unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.linalg.norm(v))


def test_the_fulcrum_estimate_recovers_a_known_pivot_point(task) -> None:  # type: ignore[no-untyped-def]
    _, X_WF, X_ET = task
    pivot = X_WF[:3, 3] + np.array([0.002, -0.003, 0.001])
    loop = loop_for(X_WF, X_ET, fulcrum_source="estimated", enabled=False, decimation=1)
    rng = np.random.default_rng(3)
    R_WF = X_WF[:3, :3]
    for i in range(12):
        tilt, azimuth = np.deg2rad(rng.uniform(3.0, 30.0)), rng.uniform(-np.pi, np.pi)
        d = R_WF @ np.array(
            [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)]
        )
        out = loop.step(
            np.zeros(7), psi=0.0, gc=[1, 1, 1], axis_point=pivot - 0.3 * d, axis_direction=d
        )
        if i == 0:  # one axis has no spread: the prior is kept
            np.testing.assert_array_equal(out.fulcrum, X_WF[:3, 3])
    np.testing.assert_allclose(loop.fulcrum, pivot, atol=1e-9)
    assert out.e_rcm < 1e-9


def test_invalid_options_are_rejected(task) -> None:  # type: ignore[no-untyped-def]
    _, X_WF, X_ET = task
    with pytest.raises(TrocarError, match="decimation"):
        loop_for(X_WF, X_ET, decimation=0)
    with pytest.raises(TrocarError, match="fulcrum_source"):
        loop_for(X_WF, X_ET, fulcrum_source="guess")
    with pytest.raises(TrocarError, match="ki"):
        RcmGains(ki=-1.0)
    with pytest.raises(TrocarError, match="tool_bandwidth"):
        loop_for(X_WF, X_ET, tool_bandwidth=-1.0)
    with pytest.raises(TrocarError, match="tool_rate"):
        loop_for(X_WF, X_ET, tool_bandwidth=4.0, tool_rate=(0.01, 0.0))
    loop = loop_for(X_WF, X_ET, tool_bandwidth=4.0)
    with pytest.raises(TrocarError, match="q_measured"):
        loop.step(
            np.zeros(7),
            psi=0.0,
            gc=[1, 1, 1],
            axis_point=X_WF[:3, 3],
            axis_direction=[0, 0, 1],
            tool_pose=np.eye(4),
        )


def creep(t: float) -> np.ndarray:
    """A grasp that creeps at a steady rate: 0.2 mm/s and 5 mrad/s on top of the grasp error."""
    axis = np.array([0.0, 1.0, 0.0])
    return np.asarray(GRASP_ERROR @ make_pose(axis_angle(axis, 0.005 * t), [2e-4 * t, 0.0, 0.0]))


def test_the_measured_tool_in_hand_follows_a_creeping_grasp_without_lag(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    k = len(path.q) // 2
    gains = RcmGains(kp=0.0, ki=0.0)  # the estimate alone
    loop = loop_for(X_WF, X_ET, gains=gains, tool_bandwidth=4.0)
    q_actual = path.q[k]
    errors, estimate_error = [], []
    for tick in range(4000):  # 4 s at 1 kHz
        X_real = X_ET @ creep(tick * 1e-3)
        X = X_WB @ fk(q_actual) @ X_real
        out = loop.step(
            path.q[k],
            psi=path.psi[k],
            gc=path.gc,
            axis_point=X[:3, 3],
            axis_direction=X[:3, 2],
            tool_pose=X,
            q_measured=q_actual,
        )
        assert out.success
        if out.updated:
            errors.append(out.e_rcm)
            estimate_error.append(float(np.abs(loop.tool_in_hand - X_real).max()))
        q_actual = out.q
    e = np.array(errors)
    assert e[0] > 1e-3  # the grasp error before the first correction
    # A double pole at exp(-4 T): after 3 s (12 time constants) the ramp is followed without a
    # steady lag (an alpha-beta estimate behind a constant rate), and between updates the
    # correction extrapolates it with its rate; the residual is the one-tick delay of this
    # kinematic plant (it reaches a reference one tick later), which tool_lead=0 ignores.
    assert e[300:].max() < 1e-6  # measured 0.35 um
    assert max(estimate_error[300:]) < 5e-6  # measured 2.2 um (entries of X_ET: m and -)


def test_the_measured_tool_in_hand_is_off_unless_asked_for(task) -> None:  # type: ignore[no-untyped-def]
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    loop = loop_for(X_WF, X_ET)  # tool_bandwidth 0: the planner's X_ET throughout
    X = X_WB @ fk(path.q[0]) @ X_ET @ GRASP_ERROR
    for _ in range(30):
        loop.step(
            path.q[0],
            psi=path.psi[0],
            gc=path.gc,
            axis_point=X[:3, 3],
            axis_direction=X[:3, 2],
            tool_pose=X,
            q_measured=path.q[0],
        )
    np.testing.assert_array_equal(loop.tool_in_hand, X_ET)


def test_a_slower_tracker_updates_once_per_sample_with_the_time_between_samples(task) -> None:  # type: ignore[no-untyped-def]
    """A 60 Hz tracker with 20 ms latency: each delivered sample updates the loop once.

    The integral's step is ``ki T e`` with ``T`` the time between the two samples' stamps (16 or
    17 ticks of 1 ms), not the 10 ms of the loop's schedule, and a held sample is never re-used.
    """
    from trocar.sim.faults import FaultInjector, TrackerModel

    paths, X_WF, X_ET = task
    path = paths["pivot"]
    k = len(path.q) // 2
    tracker = FaultInjector(seed=0, tracker=TrackerModel(rate_hz=60.0, latency_s=0.02))
    loop = loop_for(X_WF, X_ET, gains=RcmGains(ki=10.0))
    q_actual = path.q[k]
    stamps, steps = [], []
    previous = np.zeros(3)
    for tick in range(600):
        t = tick * 1e-3
        X, _, age = tracker.track(t, real_tool(q_actual, X_ET))
        out = loop.step(
            path.q[k],
            psi=path.psi[k],
            gc=path.gc,
            axis_point=X[:3, 3],
            axis_direction=X[:3, 2],
            age_ticks=round(age / 1e-3),
        )
        if out.updated:
            stamps.append(tick - round(age / 1e-3))
            steps.append((out.correction - previous, out.error))
        previous = out.correction
        q_actual = out.q
    gaps = np.diff(stamps)
    assert len(set(stamps)) == len(stamps)  # no sample used twice
    assert set(gaps[1:].tolist()) <= {16, 17}  # every 60 Hz sample after the first
    assert len(stamps) == pytest.approx(600 / (1000 / 60), abs=2)
    for gap, (step, error) in zip(gaps, steps[1:], strict=True):
        np.testing.assert_allclose(step, 10.0 * gap * 1e-3 * error, rtol=1e-9, atol=1e-15)


def test_the_kinematic_error_source_keeps_the_tracker_noise_out_of_the_pi_law(task) -> None:  # type: ignore[no-untyped-def]
    """With ``error_source = "kinematics"`` the error is that of ``X_WB fk(q) X_ET^``, exactly."""
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    rng = np.random.default_rng(3)
    loop = loop_for(X_WF, X_ET, error_source="kinematics")
    errors = []
    for k in range(len(path.q)):
        q_now = path.q[k] + 0.002  # an arm that lags its plan: a shaft about a mm off the port
        X = real_tool(q_now, X_ET)
        X[:3, 3] += rng.normal(0.0, 1e-3, 3)  # a tracker 1 mm off, which must not enter
        out = loop.step(
            path.q[k],
            psi=path.psi[k],
            gc=path.gc,
            axis_point=X[:3, 3],
            axis_direction=X[:3, 2],
            tool_pose=X,
            q_measured=q_now,
            q_now=q_now,
        )
        if out.updated:
            shaft = X_WB @ fk(q_now) @ X_ET  # tool_bandwidth 0: the planner's X_ET
            expected = float(rcm_error(X_WF[:3, 3], shaft[:3, 3], shaft[:3, 2]))
            assert out.e_rcm == pytest.approx(expected, rel=1e-9)
            errors.append(expected)
    assert min(errors) > 1e-4
    with pytest.raises(TrocarError, match="error_source"):
        RcmLoopOptions(error_source="camera")  # type: ignore[arg-type]


def test_the_adaptive_error_source_weights_the_tracker_by_its_trust(task) -> None:  # type: ignore[no-untyped-def]
    """``error_source = "adaptive"``: the error is ``e_kin + f^2 (e_tracker - e_kin)`` with the
    estimate's trust ``f`` (a noisy tracker: f well below 1), and with a noise-free tracker it is
    the tracked shaft's error, bit for bit as ``"tracker"``."""
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    rng = np.random.default_rng(5)
    options = {"tool_bandwidth": 4.0, "error_source": "adaptive"}
    noisy = loop_for(X_WF, X_ET, **options)
    clean = loop_for(X_WF, X_ET, **options)
    reference = loop_for(X_WF, X_ET, tool_bandwidth=4.0, error_source="tracker")
    trusts = []
    for k in range(len(path.q)):
        q_now = path.q[k] + 0.001
        X = real_tool(q_now, X_ET)
        X_noisy = X.copy()
        X_noisy[:3, 3] += rng.normal(0.0, 5e-4, 3)
        common = {"psi": path.psi[k], "gc": path.gc, "q_measured": q_now, "q_now": q_now}
        out = noisy.step(
            path.q[k],
            axis_point=X_noisy[:3, 3],
            axis_direction=X_noisy[:3, 2],
            tool_pose=X_noisy,
            **common,
        )
        if out.updated:
            f = min(noisy.tool.trust) ** 2
            shaft = X_WB @ fk(q_now) @ noisy.tool_in_hand
            e_kin = rcm_error_vector(X_WF[:3, 3], shaft[:3, 3], shaft[:3, 2])
            e_trk = rcm_error_vector(X_WF[:3, 3], X_noisy[:3, 3], X_noisy[:3, 2])
            expected = e_trk if f >= 1.0 else e_kin + f * (e_trk - e_kin)
            np.testing.assert_allclose(out.error, expected, rtol=1e-9, atol=1e-15)
            trusts.append(f)
        a = clean.step(
            path.q[k], axis_point=X[:3, 3], axis_direction=X[:3, 2], tool_pose=X, **common
        )
        b = reference.step(
            path.q[k], axis_point=X[:3, 3], axis_direction=X[:3, 2], tool_pose=X, **common
        )
        assert clean.tool.trust == (1.0, 1.0)
        np.testing.assert_array_equal(a.error, b.error)
    assert trusts[0] == 1.0  # no noise measured before the first change of the residuals
    assert max(trusts[10:]) < 0.05**2  # 0.5 mm of noise against the 12 um floor


def test_the_first_order_tool_estimate_closes_the_gap_by_one_minus_its_pole(task) -> None:  # type: ignore[no-untyped-def]
    """``tool_filter = "first_order"``: per update the estimate moves ``(1 - exp(-w T))`` of the
    way to a fixed measured offset (position only, no rate; a fixed bandwidth)."""
    paths, X_WF, X_ET = task
    path = paths["pivot"]
    w = 2.0
    gains = RcmGains(kp=0.0, ki=0.0)
    loop = loop_for(
        X_WF, X_ET, gains=gains, tool_bandwidth=w, tool_filter="first_order", tool_noise_floor=None
    )
    offset = np.array([4e-4, -2e-4, 1e-4])  # the tip 0.46 mm off in E, inside the rate clamp
    X_ET_real = X_ET.copy()
    X_ET_real[:3, 3] += offset
    X = X_WB @ fk(path.q[0]) @ X_ET_real
    gaps = []
    for _ in range(50):
        out = loop.step(
            path.q[0],
            psi=path.psi[0],
            gc=path.gc,
            axis_point=X[:3, 3],
            axis_direction=X[:3, 2],
            tool_pose=X,
            q_measured=path.q[0],
        )
        if out.updated:
            gaps.append(np.linalg.norm(X_ET_real[:3, 3] - loop.tool_in_hand[:3, 3]))
    np.testing.assert_allclose(np.array(gaps[1:]) / gaps[:-1], np.exp(-w * PERIOD), rtol=1e-6)
    np.testing.assert_allclose(loop.tool_in_hand[:3, :3], X_ET[:3, :3], atol=1e-12)
