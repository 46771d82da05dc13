"""The iiwa 14 kinematics against MuJoCo, finite differences, round trips and brute force."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.errors import NonFiniteError, ShapeError, UnknownNameError
from trocar.geometry import rotation_distance, wrap_angle
from trocar.kinematics import (
    GLOBAL_CONFIGURATIONS,
    arm_angle,
    elbow_angle,
    elbow_distance,
    elbow_up,
    fk,
    ik,
    jacobian,
    joint_frames,
    manipulability,
    psi_feasible,
)
from trocar.robots import asset_path, iiwa14


def random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(n, 7))


def pose_errors(X_a: np.ndarray, X_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dp = np.linalg.norm(X_a[..., :3, 3] - X_b[..., :3, 3], axis=-1)
    dr = rotation_distance(X_a[..., :3, :3], X_b[..., :3, :3])
    return dp, dr


def test_fk_at_zero_points_straight_up_with_the_reference_axes() -> None:
    frames = joint_frames(np.zeros(7))
    np.testing.assert_allclose(frames[7, :3, 3], [0.0, 0.0, 1.306], atol=1e-15)
    axes = frames[:7, :3, 2]
    expected = [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]]
    np.testing.assert_allclose(axes, expected, atol=1e-15)


def test_fk_equals_mujoco_flange_site_on_10000_random_configurations() -> None:
    model = mujoco.MjModel.from_xml_path(str(asset_path("iiwa14")))
    data = mujoco.MjData(model)
    site = model.site(iiwa14.FLANGE_SITE).id
    addr = [model.joint(name).qposadr[0] for name in iiwa14.JOINT_NAMES]
    rng = np.random.default_rng(7)
    q = random_q(rng, 10_000)
    ours = fk(q)
    theirs = np.empty_like(ours)
    for k in range(q.shape[0]):
        data.qpos[addr] = q[k]
        mujoco.mj_kinematics(model, data)
        theirs[k, :3, :3] = data.site_xmat[site].reshape(3, 3)
        theirs[k, :3, 3] = data.site_xpos[site]
    dp, dr = pose_errors(ours, theirs)
    assert dp.max() <= 1e-12
    assert dr.max() <= 1e-12


def test_ik_round_trip_over_100000_random_configurations() -> None:
    rng = np.random.default_rng(11)
    worst_joint, worst_position, worst_rotation = 0.0, 0.0, 0.0
    for _ in range(10):
        q = random_q(rng, 10_000)
        X = fk(q)
        solution = ik(X, arm_angle(q))
        assert solution.reachable.all()
        joint_error = np.abs(wrap_angle(solution.q - q[:, None, :])).max(axis=-1)
        worst_joint = max(worst_joint, float(joint_error.min(axis=-1).max()))
        rows = solution.q.reshape(-1, 7)
        assert np.isfinite(rows).all()
        dp, dr = pose_errors(fk(rows), np.repeat(X, 8, axis=0))
        worst_position = max(worst_position, float(dp.max()))
        worst_rotation = max(worst_rotation, float(dr.max()))
    assert worst_joint <= 1e-9
    assert worst_position <= 1e-10
    assert worst_rotation <= 1e-10


def test_ik_rows_carry_the_signs_of_their_global_configuration() -> None:
    rng = np.random.default_rng(3)
    q = random_q(rng, 2000)
    solution = ik(fk(q), rng.uniform(-np.pi, np.pi, 2000))
    signs = np.sign(solution.q[..., [1, 3, 5]])
    assert np.array_equal(solution.gc, GLOBAL_CONFIGURATIONS)
    assert np.array_equal(signs, np.broadcast_to(GLOBAL_CONFIGURATIONS, signs.shape))


def test_ik_gives_valid_solutions_for_every_arm_angle() -> None:
    rng = np.random.default_rng(5)
    q = random_q(rng, 50)
    X = fk(q)
    psi = np.linspace(-np.pi, np.pi, 73)
    solution = ik(X[:, None], psi[None, :])
    assert solution.q.shape == (50, 73, 8, 7)
    rows = solution.q.reshape(-1, 7)
    dp, dr = pose_errors(fk(rows), np.repeat(X, 73 * 8, axis=0))
    assert dp.max() <= 1e-10
    assert dr.max() <= 1e-10
    assert np.allclose(arm_angle(solution.q[:, 1:-1]), psi[None, 1:-1, None], atol=1e-9)


def test_within_limits_agrees_with_psi_feasible_intervals() -> None:
    rng = np.random.default_rng(13)
    q = random_q(rng, 400)
    X = fk(q)
    checked = 0
    for pose in X:
        psi = rng.uniform(-np.pi, np.pi, 4)
        solution = ik(pose[None], psi)
        for k, gc in enumerate(GLOBAL_CONFIGURATIONS):
            intervals = psi_feasible(pose, gc)
            distance = np.abs(psi[:, None] - intervals.reshape(1, -1))
            near_edge = distance.min(axis=1) < 1e-9 if intervals.size else np.zeros(4, bool)
            inside = ((intervals[:, 0] <= psi[:, None]) & (psi[:, None] <= intervals[:, 1])).any(1)
            agree = inside == solution.within_limits[:, k]
            assert np.all(agree | near_edge)
            checked += int((~near_edge).sum())
    assert checked >= 12_000


def test_psi_feasible_edges_are_where_a_joint_meets_its_limit() -> None:
    rng = np.random.default_rng(17)
    found = 0
    for pose in fk(random_q(rng, 200)):
        for gc in GLOBAL_CONFIGURATIONS:
            for edge in psi_feasible(pose, gc).ravel():
                if abs(abs(edge) - np.pi) < 1e-12:
                    continue
                k = int(np.flatnonzero((gc == GLOBAL_CONFIGURATIONS).all(axis=1))[0])
                q = ik(pose, edge).q[k]
                margin = np.minimum(q - iiwa14.Q_MIN, iiwa14.Q_MAX - q)
                assert abs(margin.min()) <= 1e-8
                found += 1
    assert found > 100


def test_ik_at_the_fully_singular_zero_configuration_is_finite_and_exact() -> None:
    X = fk(np.zeros(7))
    solution = ik(X, 0.0)
    assert np.isfinite(solution.q).all()
    dp, dr = pose_errors(fk(solution.q), np.broadcast_to(X, (8, 4, 4)))
    assert dp.max() <= 1e-12
    assert dr.max() <= 1e-12
    np.testing.assert_allclose(solution.q[0], np.zeros(7), atol=1e-12)
    assert solution.within_limits[0]


def test_unreachable_pose_gives_nan_rows_and_a_reason() -> None:
    X = np.eye(4)
    X[:3, 3] = [2.0, 0.0, 0.5]
    solution = ik(X, 0.0)
    assert not solution.reachable
    assert np.isnan(solution.q).all()
    assert not solution.within_limits.any()
    assert not solution.success
    assert "out of reach" in solution.reason()


@pytest.mark.parametrize(
    ("X", "psi", "error", "text"),
    [
        (np.eye(3), 0.0, ShapeError, "(..., 4, 4)"),
        (np.full((4, 4), np.nan), 0.0, NonFiniteError, "X_BE"),
        (np.eye(4), np.inf, NonFiniteError, "psi"),
        (np.broadcast_to(np.eye(4), (3, 4, 4)), np.zeros(2), ShapeError, "broadcast"),
    ],
)
def test_ik_rejects_malformed_input(X: np.ndarray, psi: object, error: type, text: str) -> None:
    with pytest.raises(
        error, match=text.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")
    ):
        ik(X, psi)


def test_fk_rejects_wrong_joint_count() -> None:
    with pytest.raises(ShapeError, match="q must have shape"):
        fk(np.zeros(6))


def test_jacobian_matches_central_finite_differences() -> None:
    rng = np.random.default_rng(29)
    h = 1e-6
    for q in random_q(rng, 50):
        J = jacobian(q)
        step = np.eye(7) * h
        X_plus, X_minus = fk(q + step), fk(q - step)
        dp = (X_plus[:, :3, 3] - X_minus[:, :3, 3]).T / (2 * h)
        dR = (X_plus[:, :3, :3] - X_minus[:, :3, :3]) / (2 * h)
        omega = dR @ fk(q)[:3, :3].T
        w = np.stack([omega[:, 2, 1], omega[:, 0, 2], omega[:, 1, 0]], axis=0)
        np.testing.assert_allclose(J[:3], dp, atol=1e-8)
        np.testing.assert_allclose(J[3:], w, atol=1e-8)


def test_manipulability_is_zero_at_zero_and_equals_yoshikawas_determinant_formula() -> None:
    assert manipulability(np.zeros(7)) <= 1e-12
    rng = np.random.default_rng(31)
    q = random_q(rng, 500)
    J = jacobian(q)
    yoshikawa = np.sqrt(np.linalg.det(J @ np.swapaxes(J, 1, 2)).clip(0.0))
    np.testing.assert_allclose(manipulability(q), yoshikawa, rtol=1e-9, atol=1e-10)


def test_the_two_elbow_up_tests_agree_on_10000_random_configurations() -> None:
    rng = np.random.default_rng(37)
    q = random_q(rng, 10_000)
    by_angle = elbow_up(q, test="angle")
    by_distance = elbow_up(q, test="distance")
    assert np.array_equal(by_angle, by_distance)
    assert 0.2 < by_angle.mean() < 0.8
    upper_arm_z = np.cos(q[:, 1])
    assert np.array_equal(by_angle, upper_arm_z >= 0.0)


def test_elbow_measures_at_known_configurations() -> None:
    straight = np.zeros(7)
    assert elbow_angle(straight) == pytest.approx(0.0, abs=1e-15)
    assert elbow_distance(straight) == pytest.approx(0.78, abs=1e-15)
    bent = np.zeros(7)
    bent[1] = np.pi / 2
    assert elbow_angle(bent) == pytest.approx(np.pi / 2, abs=1e-12)
    assert elbow_distance(bent) == pytest.approx(np.hypot(0.36, 0.42), abs=1e-12)
    with pytest.raises(UnknownNameError, match="allowed: 'angle', 'distance'"):
        elbow_up(straight, test="height")  # type: ignore[arg-type]


def test_psi_feasible_with_the_elbow_up_bound_agrees_with_ik_and_elbow_up() -> None:
    rng = np.random.default_rng(41)
    q_max = iiwa14.Q_MAX.copy()
    q_max[1] = np.pi / 2
    q_min = -q_max
    agreed = 0
    for pose in fk(random_q(rng, 150)):
        psi = rng.uniform(-np.pi, np.pi, 6)
        solution = ik(pose[None], psi)
        up = elbow_up(np.nan_to_num(solution.q))
        for k, gc in enumerate(GLOBAL_CONFIGURATIONS):
            intervals = psi_feasible(pose, gc, q_min=q_min, q_max=q_max)
            inside = ((intervals[:, 0] <= psi[:, None]) & (psi[:, None] <= intervals[:, 1])).any(1)
            assert np.array_equal(inside, solution.within_limits[:, k] & up[:, k])
            agreed += psi.size
    assert agreed == 150 * 6 * 8
