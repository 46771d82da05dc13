import json
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trocar.bench import run_ik_benchmark
from trocar.bench.baselines import (
    Q_START,
    TOLERANCE,
    BenchmarkValueError,
    dls_ik,
    iiwa14_urdf,
)
from trocar.errors import ShapeError
from trocar.geometry.so3 import rotation_distance
from trocar.kinematics import fk
from trocar.robots import iiwa14

# Our fk and rotation_distance measure the same errors as the solver's criterion to rounding.
CHECK = TOLERANCE * (1.0 + 1e-6)


def random_q(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(n, 7))


def pose_errors(q: np.ndarray, X: np.ndarray) -> tuple[float, float]:
    X_q = fk(q)
    position = float(np.linalg.norm(X_q[:3, 3] - X[:3, 3]))
    return position, float(rotation_distance(X_q[:3, :3], X[:3, :3]))


def test_dls_converges_to_1e_10_on_every_pose_near_its_start() -> None:
    rng = np.random.default_rng(3)
    q_goal = np.clip(Q_START + rng.uniform(-0.4, 0.4, size=(10, 7)), iiwa14.Q_MIN, iiwa14.Q_MAX)
    for X in fk(q_goal):
        result = dls_ik(X)
        position, rotation = pose_errors(result.q, X)
        assert result.success, result.reason
        assert result.reason == ""
        assert position <= CHECK
        assert rotation <= CHECK
        assert result.position_error == pytest.approx(position, abs=1e-15)
        assert 1 <= result.iterations <= 100


def test_dls_solves_most_random_poses_and_its_successes_hold_to_1e_10() -> None:
    X_goal = fk(random_q(20, seed=4))
    results = [dls_ik(X) for X in X_goal]
    assert sum(r.success for r in results) >= 16
    for result, X in zip(results, X_goal, strict=True):
        assert np.all(result.q >= iiwa14.Q_MIN)
        assert np.all(result.q <= iiwa14.Q_MAX)
        position, rotation = pose_errors(result.q, X)
        assert (position <= CHECK and rotation <= CHECK) == result.success


def test_dls_reports_an_unreachable_pose_as_failure() -> None:
    X = np.eye(4)
    X[:3, 3] = [2.0, 0.0, 0.36]
    result = dls_ik(X, max_iterations=200)
    assert not result.success
    assert result.reason != ""
    assert result.position_error > 0.8  # reach is 0.36 + 0.82 + 0.126 above the base
    assert result.iterations <= 200
    assert np.all(np.isfinite(result.q))


def test_dls_rejects_a_batch_of_poses_and_a_negative_cap() -> None:
    with pytest.raises(ShapeError, match=r"\(4, 4\)"):
        dls_ik(np.broadcast_to(np.eye(4), (2, 4, 4)))
    with pytest.raises(BenchmarkValueError, match="max_iterations >= 0"):
        dls_ik(np.eye(4), max_iterations=-1)


def test_benchmark_rejects_more_numeric_poses_than_poses() -> None:
    with pytest.raises(BenchmarkValueError, match="numeric_poses <= poses"):
        run_ik_benchmark(poses=10, numeric_poses=20)


def origin_transform(origin: ET.Element) -> np.ndarray:
    x, y, z = (float(v) for v in origin.attrib["xyz"].split())
    roll, pitch, yaw = (float(v) for v in origin.attrib["rpy"].split())
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    T[:3, 3] = [x, y, z]
    return T


def urdf_fk(root: ET.Element, q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    revolute = 0
    for joint in root.iter("joint"):
        T = T @ origin_transform(joint.find("origin"))
        if joint.attrib["type"] == "revolute":
            rz = np.eye(4)
            rz[:3, :3] = Rotation.from_rotvec([0.0, 0.0, q[revolute]]).as_matrix()
            T = T @ rz
            revolute += 1
    return T


def test_generated_urdf_chains_to_our_fk_within_1e_12() -> None:
    root = ET.fromstring(iiwa14_urdf())
    joints = list(root.iter("joint"))
    assert [j.attrib["name"] for j in joints[:7]] == list(iiwa14.JOINT_NAMES)
    assert [j.attrib["type"] for j in joints] == ["revolute"] * 7 + ["fixed"]
    for i, joint in enumerate(joints[:7]):
        assert joint.find("axis").attrib["xyz"] == "0 0 1"
        limit = joint.find("limit").attrib
        assert float(limit["lower"]) == iiwa14.Q_MIN[i]
        assert float(limit["upper"]) == iiwa14.Q_MAX[i]
    for q in random_q(200, seed=6):
        np.testing.assert_allclose(urdf_fk(root, q), fk(q), rtol=0.0, atol=1e-12)


def test_trac_ik_fk_equals_ours_and_its_solutions_reach_the_pose() -> None:
    pytest.importorskip("pytracik")
    from trocar.bench.baselines import TracIK

    # TRAC-IK stops at a wall-clock timeout: give it room so a loaded machine cannot fail this.
    solver = TracIK(timeout_s=0.5)
    lower, upper = solver.joint_limits()
    np.testing.assert_allclose(lower, iiwa14.Q_MIN, atol=1e-6)  # pytracik stores float32 limits
    np.testing.assert_allclose(upper, iiwa14.Q_MAX, atol=1e-6)
    for q in random_q(50, seed=7):
        np.testing.assert_allclose(solver.fk(q), fk(q), rtol=0.0, atol=1e-12)
    q_goal = Q_START + np.array([0.2, -0.1, 0.3, 0.2, -0.2, 0.1, 0.4])
    X = fk(q_goal)
    result = solver.solve(X)
    position, rotation = pose_errors(result.q, X)
    assert result.success, result.reason
    assert position <= CHECK
    assert rotation <= 1e-6  # KDL treats rotations below about 1e-6 rad as zero
    assert result.position_error == pytest.approx(position, abs=1e-15)


def test_benchmark_returns_every_key_with_sane_values() -> None:
    report = run_ik_benchmark(poses=200, numeric_poses=20)
    json.dumps(report, allow_nan=False)
    assert (report["poses"], report["seed"], report["numeric_poses"]) == (200, 0, 20)
    assert report["max_position_error_m"] <= 1e-10
    assert report["max_rotation_error_rad"] <= 1e-10
    assert report["roundtrip_max_joint_error_rad"] <= 1e-9
    assert report["analytic_solutions"] >= 200
    assert report["analytic_us_per_pose"] > 0.0
    assert report["analytic_batch_poses_per_s"] > 0.0
    assert report["numeric_baseline"] == "damped least squares (KDL-style)"
    assert 0.5 <= report["numeric_success_rate"] <= 1.0
    assert report["numeric_max_position_error_m"] <= CHECK
    assert report["numeric_max_rotation_error_rad"] <= CHECK
    assert 1.0 <= report["numeric_iterations_median"] <= 500.0
    assert report["speedup"] == pytest.approx(
        report["numeric_us_per_pose"] / report["analytic_us_per_pose"]
    )
    if report["trac_ik_available"]:
        assert 0.0 <= report["trac_ik_verified_success_rate"] <= report["trac_ik_success_rate"]
        assert report["trac_ik_success_rate"] <= 1.0
        assert report["trac_ik_max_position_error_m"] <= CHECK
        assert report["trac_ik_tolerance"] == pytest.approx(1e-10 / math.sqrt(3.0))
        assert report["trac_ik_speedup"] > 0.0
    else:
        assert "pytracik" in report["trac_ik_reason"]
    assert set(report["machine"]) == {"python", "numpy", "cpu_count", "platform"}


def test_benchmark_reports_trac_ik_unavailable_without_pytracik(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "pytracik", None)  # makes `import pytracik` fail
    report = run_ik_benchmark(poses=20, numeric_poses=5)
    assert report["trac_ik_available"] is False
    assert "pytracik is not installed" in report["trac_ik_reason"]
    assert "trac_ik_speedup" not in report
    assert report["max_position_error_m"] <= 1e-10
