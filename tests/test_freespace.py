"""Free-space planning with fake collision checkers: paths, timing, re-check, failures."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from trocar.errors import ShapeError
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk, joint_frames, manipulability
from trocar.planning.freespace import (
    ClearanceChecker,
    FreeSpaceError,
    FreeSpaceOptions,
    FreeSpacePlan,
    TimedPath,
    displacement_bound,
    displacement_radii,
    plan_free,
    recheck,
    time_parameterise,
)
from trocar.planning.freespace.timed import evaluate
from trocar.planning.freespace.validity import StateValidity
from trocar.planning.trajectory import Trajectory, free_move, joint_move
from trocar.robots import iiwa14

START = np.array([-0.8, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])
GOAL = np.array([0.8, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])


class SphereWorld:
    """Cartesian spheres; the arm as capsules shoulder-elbow-wrist-flange-tool point (fk)."""

    def __init__(self, centers: npt.ArrayLike, radii: npt.ArrayLike, *, tool: float = 0.2):
        self.centers = np.atleast_2d(np.asarray(centers, dtype=np.float64))
        self.radii = np.atleast_1d(np.asarray(radii, dtype=np.float64))
        self.link_radius = 0.07
        self.tool = tool

    def clearances(self, q: npt.ArrayLike) -> FloatArray:
        """Clearance of many configurations (n, 7) -> (n,) [m]."""
        F = joint_frames(np.atleast_2d(q))
        points = F[:, [0, 2, 4, 7], :3][..., 3]
        tip = F[:, 7, :3, 3] + self.tool * F[:, 7, :3, 2]
        P = np.concatenate([points, tip[:, None, :]], axis=1)  # (n, 5, 3)
        a, ab = P[:, :-1], np.diff(P, axis=1)  # (n, 4, 3)
        ap = self.centers[None, :, None, :] - a[:, None]  # (n, k, 4, 3)
        t = np.clip((ap * ab[:, None]).sum(-1) / (ab * ab).sum(-1)[:, None], 0.0, 1.0)
        d = np.linalg.norm(ap - t[..., None] * ab[:, None], axis=-1)
        gap = d - self.link_radius - self.radii[None, :, None]
        return np.asarray(gap.min(axis=(1, 2)))

    def clearance(self, q: FloatArray) -> float:
        return float(self.clearances(q)[0])

    def is_valid(self, q: FloatArray, clearance: float) -> bool:
        return self.clearance(q) >= clearance


class JointShell:
    """Invalid where ``r_in <= |q - center| <= r_out`` (a shell in joint space, 0.1 m per rad)."""

    def __init__(self, center: FloatArray, r_in: float, r_out: float) -> None:
        self.center, self.r_in, self.r_out = center, r_in, r_out

    def clearance(self, q: FloatArray) -> float:
        d = float(np.linalg.norm(q - self.center))
        return 0.1 * max(self.r_in - d, d - self.r_out)

    def is_valid(self, q: FloatArray, clearance: float) -> bool:
        return self.clearance(q) >= clearance


def _blocking_world() -> SphereWorld:
    """A sphere where the flange passes halfway along the straight line START -> GOAL."""
    return SphereWorld([fk(0.5 * (START + GOAL))[:3, 3]], [0.12])


@pytest.fixture(scope="module")
def world() -> SphereWorld:
    return _blocking_world()


@pytest.fixture(scope="module")
def plan(world: SphereWorld) -> FreeSpacePlan:
    return plan_free(START, GOAL, world, options=FreeSpaceOptions(seed=3))


def test_the_fake_checkers_satisfy_the_protocol(world: SphereWorld) -> None:
    assert isinstance(world, ClearanceChecker)
    assert isinstance(JointShell(GOAL, 0.1, 0.2), ClearanceChecker)


def test_the_planner_goes_around_an_obstacle_that_the_straight_line_hits(
    world: SphereWorld, plan: FreeSpacePlan
) -> None:
    line = START + np.linspace(0.0, 1.0, 101)[:, None] * (GOAL - START)
    assert world.clearances(line).min() < -0.1
    assert plan.success, plan.reason
    assert plan.reason == ""
    assert not plan.direct
    assert plan.planner == "rrtconnect"
    assert plan.path_length_rad > plan.straight_length_rad
    assert plan.straight_length_rad == pytest.approx(1.6, abs=1e-12)
    assert plan.tries >= 1
    assert plan.checks > 100
    assert plan.min_clearance_m >= 0.005


def test_the_path_runs_from_exactly_the_start_to_exactly_the_goal(plan: FreeSpacePlan) -> None:
    timed = plan.trajectory
    assert timed is not None
    np.testing.assert_array_equal(plan.waypoints[0], START)
    np.testing.assert_array_equal(plan.waypoints[-1], GOAL)
    q, _, _ = timed.sample([0.0, timed.duration])
    np.testing.assert_array_equal(q[0], START)
    np.testing.assert_array_equal(q[1], GOAL)
    # Just inside the ends the spline is continuous with them (1 us at <= 1.2 rad/s).
    inside = timed.sample([1e-6, timed.duration - 1e-6])[0]
    np.testing.assert_allclose(inside, [START, GOAL], atol=2e-6)


def test_every_point_of_the_timed_path_is_valid_when_checked_far_finer_than_the_planner(
    world: SphereWorld, plan: FreeSpacePlan
) -> None:
    timed = plan.trajectory
    assert timed is not None
    # 0.1 ms steps move a joint by at most 1.2e-4 rad (the planner checks every 0.01 rad).
    t = np.arange(0.0, timed.duration, 1e-4)
    q = timed.sample(t)[0]
    assert np.abs(np.diff(q, axis=0)).max() <= 1.3e-4
    clearance = world.clearances(q)
    # The re-check demands 5 mm at its states, 1 mm apart: >= 4 mm everywhere.
    assert clearance.min() >= 0.004
    assert clearance.min() >= plan.min_clearance_m - 0.001
    assert np.all(q >= iiwa14.Q_MIN)
    assert np.all(q <= iiwa14.Q_MAX)
    assert manipulability(q).min() >= FreeSpaceOptions().manipulability_floor


def test_speeds_and_accelerations_stay_within_the_limits(plan: FreeSpacePlan) -> None:
    timed = plan.trajectory
    assert timed is not None
    o = FreeSpaceOptions()
    t = np.arange(0.0, timed.duration, 1e-3)
    _, qd, qdd = timed.sample(t)
    # Relative tolerance 1e-6: the timing is stretched 0.1 % beyond its densely sampled peaks.
    assert np.all(np.abs(qd) <= o.joint_speed * (1 + 1e-6))
    assert np.all(np.abs(qdd) <= o.joint_acceleration * (1 + 1e-6))
    # A time-optimal timing uses its limits: some joint reaches 90 % of a limit.
    assert max((np.abs(qd) / o.joint_speed).max(), (np.abs(qdd) / o.joint_acceleration).max()) > 0.9


def test_the_trajectory_rests_at_both_ends(plan: FreeSpacePlan) -> None:
    timed = plan.trajectory
    assert timed is not None
    o = FreeSpaceOptions()
    _, qd, _ = timed.sample([0.0, timed.duration])
    np.testing.assert_array_equal(qd, np.zeros((2, 7)))
    # Leaving rest, the speed grows no faster than the acceleration allows: |qd(t)| <= a t.
    t = np.linspace(0.0, 0.05, 51)
    _, qd_start, _ = timed.sample(t)
    _, qd_end, _ = timed.sample(timed.duration - t)
    bound = o.joint_acceleration * t[:, None] * (1 + 1e-6) + 1e-12
    assert np.all(np.abs(qd_start) <= bound)
    assert np.all(np.abs(qd_end) <= bound)


def test_velocity_and_acceleration_are_the_derivatives_of_position(plan: FreeSpacePlan) -> None:
    timed = plan.trajectory
    assert timed is not None
    dt = 1e-5
    t = np.linspace(0.01, timed.duration - 0.01, 97)
    q_plus, qd_plus, _ = timed.sample(t + dt)
    q_minus, qd_minus, _ = timed.sample(t - dt)
    _, qd, qdd = timed.sample(t)
    # Central differences: O(dt^2) error on smooth pieces; qdd jumps at grid points (const accel),
    # so at most a few samples straddle one and are excluded by the 1e-3 quantile.
    np.testing.assert_allclose((q_plus - q_minus) / (2 * dt), qd, atol=1e-6)
    error = np.abs((qd_plus - qd_minus) / (2 * dt) - qdd).max(axis=1)
    assert np.quantile(error, 0.9) <= 1e-4


def test_the_recheck_states_are_at_most_one_millimetre_apart_at_every_arm_point(
    world: SphereWorld, plan: FreeSpacePlan
) -> None:
    timed = plan.trajectory
    assert timed is not None
    o = FreeSpaceOptions()
    validity = StateValidity(world, clearance=o.clearance, manipulability_floor=0.005)
    result = recheck(timed, validity, lever=o.lever_m, step=o.recheck_step_m, floor=0.005)
    assert result.passed
    assert result.checks == plan.checks
    assert result.max_step_m <= 0.001
    q = timed.sample(result.t)[0]
    F = joint_frames(q)
    lever_points = F[:, 7, :3, 3, None] + o.lever_m * F[:, 7, :3, :3]  # 0.6 m along x, y, z of E
    points = np.concatenate([F[:, :, :3, 3], np.moveaxis(lever_points, -1, 1)], axis=1)
    assert np.linalg.norm(np.diff(points, axis=0), axis=2).max() <= 0.001


def test_the_displacement_bound_bounds_the_motion_of_every_arm_point() -> None:
    rng = np.random.default_rng(7)
    lever = 0.6
    radii = displacement_radii(lever)
    np.testing.assert_allclose(radii, [1.546, 1.546, 1.126, 1.126, 0.726, 0.726, 0.726])
    directions = rng.normal(size=(20, 3))
    directions *= lever / np.linalg.norm(directions, axis=1, keepdims=True)
    worst = 0.0
    for scale in (1e-3, 1e-2, 0.1, 0.5):
        q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(200, 7))
        dq = rng.normal(size=(200, 7)) * scale
        bound = displacement_bound(dq, radii)
        for a, b in ((q, q + dq),):
            Fa, Fb = joint_frames(a), joint_frames(b)
            moved = [np.linalg.norm(Fb[:, :, :3, 3] - Fa[:, :, :3, 3], axis=2)]
            for u in directions:  # points 0.6 m from the flange, fixed in the flange frame
                pa = Fa[:, 7, :3, :3] @ u + Fa[:, 7, :3, 3]
                pb = Fb[:, 7, :3, :3] @ u + Fb[:, 7, :3, 3]
                moved.append(np.linalg.norm(pb - pa, axis=1)[:, None])
            largest = np.concatenate(moved, axis=1).max(axis=1)
            assert np.all(largest <= bound * (1 + 1e-12))
            worst = max(worst, float((largest / bound).max()))
    # The bound is conservative but not vacuous: some motion uses more than a third of it.
    assert worst > 1 / 3


def test_a_goal_in_collision_fails_with_a_clear_reason(world: SphereWorld) -> None:
    result = plan_free(START, 0.5 * (START + GOAL), world)
    assert not result.success
    assert result.reason.startswith("goal invalid: in collision: clearance")
    assert result.trajectory is None
    assert result.waypoints.shape == (0, 7)
    assert result.tries == 0


def test_a_goal_outside_the_joint_limits_fails_with_a_clear_reason(world: SphereWorld) -> None:
    goal = GOAL.copy()
    goal[1] = 2.2
    result = plan_free(START, goal, world)
    assert not result.success
    assert result.reason.startswith("goal outside the joint limits: q2 = 2.2000 rad not in")


def test_a_start_near_the_elbow_singularity_fails_with_its_manipulability(
    world: SphereWorld,
) -> None:
    start = START.copy()
    start[3] = -0.01
    result = plan_free(start, GOAL, world)
    assert result.reason.startswith("start invalid: manipulability")
    assert "q4 = -0.010" in result.reason


def test_start_and_goal_on_opposite_elbow_sides_fail_without_a_search(world: SphereWorld) -> None:
    goal = GOAL.copy()
    goal[3] = 1.2
    result = plan_free(START, goal, world)
    assert result.reason.startswith("start and goal on opposite sides of the elbow singularity")
    assert result.tries == 0


def test_a_goal_enclosed_by_obstacles_fails_with_no_path_after_every_try() -> None:
    shell = JointShell(GOAL, 0.3, 0.5)
    options = FreeSpaceOptions(budget_s=0.2, retries=1)
    result = plan_free(START, GOAL, shell, options=options)
    assert not result.success
    assert result.reason == "no_path: 2 tries of 0.2 s each found no path"
    assert result.tries == 2


def test_a_wall_thinner_than_the_planner_resolution_is_caught_by_the_recheck() -> None:
    class Slab:
        """Invalid within 1 mrad of the plane q1 = 0 (the planner checks every 10 mrad)."""

        def clearance(self, q: FloatArray) -> float:
            return 0.1 * (abs(float(q[0])) - 1e-3)

        def is_valid(self, q: FloatArray, clearance: float) -> bool:
            return self.clearance(q) >= clearance

    options = FreeSpaceOptions(budget_s=0.1, retries=1, clearance=0.0)
    result = plan_free(START, GOAL, Slab(), options=options)
    assert not result.success
    assert result.reason.startswith("re-check failed: clearance")
    assert result.min_clearance_m < 0.0


def test_the_same_seed_gives_the_same_path(world: SphereWorld, plan: FreeSpacePlan) -> None:
    again = plan_free(START, GOAL, world, options=FreeSpaceOptions(seed=3))
    np.testing.assert_array_equal(again.waypoints, plan.waypoints)
    assert again.trajectory is not None
    assert plan.trajectory is not None
    assert again.trajectory.duration == plan.trajectory.duration
    other = plan_free(START, GOAL, world, options=FreeSpaceOptions(seed=4))
    assert other.success
    assert other.waypoints.shape != plan.waypoints.shape or not np.array_equal(
        other.waypoints, plan.waypoints
    )


def test_a_free_straight_line_is_the_path_without_a_search() -> None:
    result = plan_free(START, GOAL, SphereWorld([[5.0, 5.0, 5.0]], [0.1]))
    assert result.success
    assert result.direct
    assert result.waypoints.shape == (2, 7)
    assert result.path_length_rad == pytest.approx(result.straight_length_rad, rel=1e-6)


def test_rrtstar_stopped_on_its_check_count_is_reproducible_and_valid(world: SphereWorld) -> None:
    options = FreeSpaceOptions(planner="rrtstar", budget_s=10.0, max_checks=20_000, seed=3)
    first = plan_free(START, GOAL, world, options=options)
    again = plan_free(START, GOAL, world, options=options)
    assert first.success, first.reason
    assert first.planner == "rrtstar"
    np.testing.assert_array_equal(first.waypoints, again.waypoints)
    assert first.min_clearance_m >= 0.005
    # Measured on this query (seeds 0-5, 20000 checks, both shortcut afterwards): RRT* median
    # 2.43 rad against RRTConnect's 2.15 rad; RRT* is NOT shorter at this effort, since its
    # first paths improve little in 20000 checks of 7-D space. Both stay within 1.7x the line.
    assert first.path_length_rad <= 1.7 * first.straight_length_rad


def test_sampling_a_free_segment_equals_sampling_its_timed_path(plan: FreeSpacePlan) -> None:
    timed = plan.trajectory
    assert timed is not None
    o = FreeSpaceOptions()
    before = joint_move(
        "home", START + 0.1, START, joint_speed=o.joint_speed, joint_acceleration=2 * o.joint_speed
    )
    segment = free_move("transport", timed, planning_time_s=plan.planning_time_s)
    after = joint_move(
        "place", GOAL, GOAL - 0.1, joint_speed=o.joint_speed, joint_acceleration=2 * o.joint_speed
    )
    assert segment.kind == "free"
    assert segment.duration == timed.duration
    np.testing.assert_array_equal(segment.q_start, START)
    np.testing.assert_array_equal(segment.q_end, GOAL)
    trajectory = Trajectory([before, segment, after])
    sampled = trajectory.sample(1e-3)
    t0 = trajectory.start_times[1]
    mask = sampled.segment == 1
    q, qd, qdd = timed.sample(sampled.t[mask] - t0)
    np.testing.assert_array_equal(sampled.q[mask], q)
    np.testing.assert_array_equal(sampled.qd[mask], qd)
    np.testing.assert_array_equal(sampled.qdd[mask], qdd)
    assert set(sampled.phase[mask]) == {"transport"}
    # The joins: the move before ends exactly at the start, the move after starts at the goal.
    np.testing.assert_array_equal(before.sample(before.duration)[0][0], timed.sample(0.0)[0][0])
    np.testing.assert_array_equal(after.sample(0.0)[0][0], timed.sample(timed.duration)[0][0])
    # No jump across the joins at 1 ms sampling (<= 1.2 rad/s * 1 ms).
    assert np.abs(np.diff(sampled.q, axis=0)).max() <= 1.2e-3


def test_a_zero_length_path_is_a_timed_path_of_duration_zero() -> None:
    v, a = np.ones(7), np.ones(7)
    timed = time_parameterise(
        np.array([START, START]), joint_speed=v, joint_acceleration=a, max_gap=0.1
    )
    assert isinstance(timed, TimedPath)
    assert timed.duration == 0.0
    q, qd, qdd = timed.sample([0.0, 1.0])
    np.testing.assert_array_equal(q, [START, START])
    assert not qd.any()
    assert not qdd.any()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"planner": "prm"}, "planner must be one of rrtconnect, rrtstar"),
        ({"budget_s": 0.0}, "budget_s must be a finite number > 0 [s]"),
        ({"clearance": -0.01}, "clearance must be a finite number >= 0 [m]"),
        ({"retries": -1}, "retries must be an integer >= 0"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"joint_speed": np.zeros(7)}, "joint_speed must be 7 positive values [rad/s]"),
        ({"resolution": float("nan")}, "resolution must be a finite number > 0 [rad]"),
    ],
)
def test_options_reject_values_that_are_not_allowed(
    kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(FreeSpaceError) as error:
        FreeSpaceOptions(**kwargs)  # type: ignore[arg-type]
    assert message in str(error.value)


def test_a_start_of_the_wrong_shape_is_misuse(world: SphereWorld) -> None:
    with pytest.raises(ShapeError):
        plan_free(np.zeros(6), GOAL, world)


def test_the_vectorised_evaluation_equals_toppras_own() -> None:
    waypoints = np.array(
        [np.zeros(7), np.full(7, 0.4), np.array([0.8, 0.1, -0.3, 0.9, 0.2, 0.5, 0.0])]
    )
    timed = time_parameterise(
        waypoints,
        joint_speed=np.full(7, 1.0),
        joint_acceleration=np.full(7, 2.0),
        max_gap=0.1,
    )
    assert timed is not None
    timing = timed._timing
    tau = np.random.default_rng(3).uniform(0.0, float(timing.duration), 500)
    q, qd, qdd = evaluate(timing, tau)
    np.testing.assert_allclose(q, timing(tau), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd, timing(tau, 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qdd, timing(tau, 2), rtol=0, atol=1e-10)
