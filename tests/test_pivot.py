"""The pivot solver and the task planner: RCM-exact, elbow-up, inside limits, smooth in time."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from trocar.geometry import make_pose, rot_x
from trocar.kinematics import elbow_up, fk, ik
from trocar.planning.pivot_task import PHASES, TaskLimits, plan_pivot_task
from trocar.rcm.frames import tool_in_flange
from trocar.rcm.motion import MotionError, ToolMotion
from trocar.rcm.paths import Circle, Line, rp3b_line
from trocar.rcm.pivot import PivotOptions, PortSetup, solve_motion
from trocar.robots import iiwa14, scene
from trocar.scenario import load_scenario, resolve_scenario, shipped_scenarios
from trocar.task.plans import task_limits


@pytest.fixture(scope="module")
def setup() -> PortSetup:
    return PortSetup(
        X_WF=np.asarray(scene.X_WF[1]),
        X_WB=np.asarray(scene.X_WB),
        X_ET=tool_in_flange([-0.49, 0.0, 0.095], [-1.0, 0.0, 0.0]),
    )


def independent_rcm_error(setup: PortSetup, q: np.ndarray) -> np.ndarray:
    """Point-to-line distance by the closest point, from fk written out as products of poses."""
    X_WT = setup.X_WB @ fk(q) @ setup.X_ET
    p, d = X_WT[:, :3, 3], X_WT[:, :3, 2]
    o = setup.X_WF[:3, 3]
    t = ((o - p) * d).sum(axis=1, keepdims=True)
    return np.linalg.norm(o - (p + t * d), axis=1)


@pytest.fixture(scope="module")
def rp3b(setup: PortSetup):  # type: ignore[no-untyped-def]
    solution = solve_motion(ToolMotion(rp3b_line()), setup)
    assert solution.success, solution.reason
    return solution


def test_rp3b_joint_path_is_elbow_up_inside_limits_and_one_configuration(rp3b) -> None:  # type: ignore[no-untyped-def]
    path = rp3b.path
    assert np.all(elbow_up(path.q))
    assert np.all(path.q >= iiwa14.Q_MIN)
    assert np.all(path.q <= iiwa14.Q_MAX)
    np.testing.assert_array_equal(
        np.sign(path.q[:, [1, 3, 5]]), np.broadcast_to(path.gc, (path.q.shape[0], 3))
    )
    assert np.abs(np.diff(path.q, axis=0)).max() <= 0.05


def test_rp3b_interpolant_keeps_the_rcm_within_1e_9_on_a_10x_grid(setup: PortSetup, rp3b) -> None:  # type: ignore[no-untyped-def]
    path = rp3b.path
    spline = path.interpolant()
    sigma = np.linspace(0.0, path.length, 10 * path.sigma.size + 1)
    assert independent_rcm_error(setup, spline(sigma)).max() <= 1e-9
    assert rp3b.rcm_check_max_m <= 1e-9
    # The stored samples are exact IK solutions: the RCM error there is rounding only.
    assert independent_rcm_error(setup, path.q).max() <= 1e-12


def test_rp3b_tip_follows_the_line(setup: PortSetup, rp3b) -> None:  # type: ignore[no-untyped-def]
    X_WT = setup.X_WB @ fk(rp3b.path.q) @ setup.X_ET
    tip_F = (X_WT[:, :3, 3] - setup.X_WF[:3, 3]) @ setup.X_WF[:3, :3]
    np.testing.assert_allclose(tip_F, rp3b_line().position(rp3b.path.s), atol=1e-12)
    np.testing.assert_allclose(tip_F[0], [0.0, 0.0, -0.1], atol=1e-12)
    np.testing.assert_allclose(tip_F[-1], [0.0, 0.1, -0.1], atol=1e-12)


def test_optimal_arm_angle_scores_at_least_the_best_constant_one(setup: PortSetup, rp3b) -> None:  # type: ignore[no-untyped-def]
    constant = solve_motion(ToolMotion(rp3b_line()), setup, PivotOptions(psi_mode="constant"))
    assert constant.success
    assert np.ptp(constant.path.psi) <= 1e-12
    assert rp3b.objective >= constant.objective - 1e-12


def test_fixed_end_arm_angle_is_met_exactly(setup: PortSetup, rp3b) -> None:  # type: ignore[no-untyped-def]
    psi_end = float(rp3b.path.psi[0]) + 0.05
    axial = ToolMotion.axial_line(-0.05, 0.1)
    solution = solve_motion(axial, setup, psi_end=psi_end, gc=rp3b.path.gc)
    assert solution.success, solution.reason
    assert solution.path.psi[-1] == pytest.approx(psi_end, abs=1e-12)
    expected = ik(setup.flange_targets(axial, 1.0), psi_end).q
    k = int(np.flatnonzero((expected[:, [1, 3, 5]] * rp3b.path.gc > 0).all(axis=1))[0])
    np.testing.assert_allclose(solution.path.q[-1], expected[k], atol=1e-12)


def test_an_unreachable_path_fails_with_out_of_reach(setup: PortSetup) -> None:
    far = PortSetup(X_WF=make_pose(rot_x(0.0), [2.0, 0.0, 1.2]), X_WB=setup.X_WB, X_ET=setup.X_ET)
    solution = solve_motion(ToolMotion(rp3b_line()), far)
    assert not solution.success
    assert solution.failure == "out_of_reach"
    assert solution.failure_s == 0.0
    assert "out of the arm's reach at s = 0.0000" in solution.reason


def test_a_too_wide_circle_fails_with_the_first_bad_s(setup: PortSetup) -> None:
    solution = solve_motion(ToolMotion(Circle([0.0, 0.0, -0.1], 0.1)), setup)
    assert not solution.success
    assert solution.failure in ("joint_limit", "singular", "elbow_down", "out_of_reach")
    assert solution.failure_s is not None
    assert 0.0 <= solution.failure_s <= 1.0
    assert f"s = {solution.failure_s:.4f}" in solution.reason


def test_a_pivot_through_the_fulcrum_is_rejected() -> None:
    with pytest.raises(MotionError, match="within 1 mm of the fulcrum"):
        ToolMotion(Line([0.0, 0.0, -0.05], [0.0, 0.0, 0.05]))


@pytest.fixture(scope="module")
def limits() -> TaskLimits:
    return TaskLimits(
        tip_speed=0.02,
        tip_acceleration=0.05,
        insertion_speed=0.02,
        joint_speed=0.5 * iiwa14.QD_MAX,
        joint_acceleration=np.full(7, 1.0),
        approach_height=0.05,
        dwell=1.0,
    )


def test_task_plan_has_every_phase_and_a_continuous_smooth_trajectory(
    setup: PortSetup, limits: TaskLimits
) -> None:
    q0 = np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0])
    plan = plan_pivot_task(setup, ToolMotion(rp3b_line()), q0, limits)
    assert plan.success, plan.reason
    assert [p.name for p in plan.phases] == list(PHASES)
    sampled = plan.trajectory.sample(1e-3)
    np.testing.assert_allclose(sampled.q[0], q0, atol=1e-12)
    np.testing.assert_allclose(sampled.q[-1], plan.trajectory.segments[1].q_start, atol=1e-12)
    # Limits: speed and acceleration, with rounding slack.
    assert np.all(np.abs(sampled.qd) <= limits.joint_speed * (1 + 1e-9))
    assert np.all(np.abs(sampled.qdd) <= limits.joint_acceleration * (1 + 1e-6))
    # Continuity: no step larger than the speed limit allows in 1 ms.
    assert np.all(np.abs(np.diff(sampled.q, axis=0)) <= limits.joint_speed * 1e-3 * (1 + 1e-6))
    # Rest at every segment boundary (smooth start and stop).
    boundaries = np.searchsorted(sampled.t, plan.trajectory.start_times[1:] - 1e-12)
    assert np.abs(sampled.qd[boundaries]).max() <= 1e-3
    # RCM from insertion on, by the independent formula, at the 1 kHz samples.
    constrained = sampled.phase != "approach"
    assert independent_rcm_error(setup, sampled.q[constrained]).max() <= 1e-9
    # Tip speed while pivoting stays within 20 mm/s.
    X_WT = setup.X_WB @ fk(sampled.q) @ setup.X_ET
    pivoting = np.flatnonzero(sampled.phase == "pivot")
    tip_speed = np.linalg.norm(np.diff(X_WT[pivoting, :3, 3], axis=0), axis=1) / 1e-3
    assert tip_speed.max() <= 0.02 * (1 + 1e-3)


def test_task_plan_failure_keeps_the_phases_before_it(setup: PortSetup, limits: TaskLimits) -> None:
    q0 = np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0])
    plan = plan_pivot_task(setup, ToolMotion(Circle([0.0, 0.0, -0.1], 0.1)), q0, limits)
    assert not plan.success
    assert plan.failure_phase == "pivot"
    statuses = [p.status for p in plan.phases]
    assert statuses[:3] == ["success", "success", "failed"]
    assert set(statuses[3:]) == {"skipped"}
    assert {s.phase for s in plan.trajectory.segments} == {"approach", "insertion"}


@pytest.mark.parametrize("name", list(shipped_scenarios()))
def test_every_shipped_task_plan_joins_its_segments_without_a_jump(name: str) -> None:
    # A path that starts off the port axis gets a lead-in, which must end in the pose the pivot
    # starts from (with a roll profile, at the pivot's start roll: port_F1 once jumped 3.3 rad).
    scenario = load_scenario(resolve_scenario(name))
    setup = PortSetup(
        X_WF=scenario.port.X_WF, X_WB=np.asarray(scene.X_WB), X_ET=scenario.instrument.X_ET
    )
    motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
    plan = plan_pivot_task(
        setup,
        motion,
        np.asarray(scenario.motion.start_q),
        task_limits(scenario),
        scenario.planner.options(),
    )
    assert plan.success, plan.reason
    segments = plan.trajectory.segments
    for a, b in itertools.pairwise(segments):
        np.testing.assert_allclose(a.q_end, b.q_start, atol=1e-9, err_msg=f"{a.phase} -> {b.phase}")


def test_a_task_kept_on_the_elbow_side_of_its_start_never_crosses_q4_zero() -> None:
    scenario = load_scenario(resolve_scenario("port_F4"))
    setup = PortSetup(scenario.port.X_WF, np.asarray(scene.X_WB), scenario.instrument.X_ET)
    motion = ToolMotion(scenario.path)
    starts = (np.asarray(scenario.motion.start_q), np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0]))
    for k, q0 in enumerate(starts):
        plan = plan_pivot_task(
            setup, motion, q0, task_limits(scenario), scenario.planner.options(), keep_sides=True
        )
        # The default start's side reaches port F4 (without keep_sides the planner took the
        # other elbow side there); the old start's side may not, and then the plan says so.
        assert plan.success or k == 1, plan.reason
        if not plan.success:
            continue
        q = plan.trajectory.sample(1e-3).q
        assert np.all(np.sign(q[:, 3]) == np.sign(q0[3]))
