"""Benchmark of the closed-form IK against numeric baselines on the same random poses.

Joint vectors are drawn uniformly inside the joint limits from a seeded generator; their flange
poses ``X = fk(q)`` and arm angles ``psi = arm_angle(q)`` are the targets. The analytic solver is
timed one pose per call (all 8 global configurations) and batched; its accuracy is checked by
forward kinematics of every returned row. The numeric baselines (:mod:`trocar.bench.baselines`)
solve the first ``numeric_poses`` targets one per call from the fixed start configuration.
"""

from __future__ import annotations

import os
import platform
import sys
import time

import numpy as np

from trocar.bench.baselines import (
    MAX_ITERATIONS,
    Q_START,
    TOLERANCE,
    BaselineUnavailableError,
    BenchmarkValueError,
    NumericIKResult,
    TracIK,
    dls_ik,
)
from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import rotation_distance, wrap_angle
from trocar.kinematics import arm_angle, fk, ik
from trocar.robots import iiwa14

NUMERIC_BASELINE = "damped least squares (KDL-style)"
_WARMUP_POSES = 16


def machine_info() -> dict[str, object]:
    """Python and numpy versions, CPU count and platform of this machine."""
    return {
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "cpu_count": os.cpu_count() or 0,
        "platform": platform.platform(),
    }


def _analytic(X: FloatArray, psi: FloatArray, q_true: FloatArray) -> dict[str, float]:
    """Time and check the closed-form solver on every pose."""
    n = X.shape[0]
    ik(X[:_WARMUP_POSES], psi[:_WARMUP_POSES])  # compiles (or loads) the kernel; not timed
    for i in range(min(n, _WARMUP_POSES)):
        ik(X[i], psi[i])
    per_call = np.empty(n)
    for i in range(n):
        start = time.perf_counter()
        ik(X[i], psi[i])
        per_call[i] = time.perf_counter() - start
    start = time.perf_counter()
    solution = ik(X, psi)
    batch_s = time.perf_counter() - start

    rows = ~np.isnan(solution.q[..., 0])
    X_rows = fk(solution.q[rows])
    X_goal = np.broadcast_to(X[:, None], (n, 8, 4, 4))[rows]
    position = np.linalg.norm(X_rows[:, :3, 3] - X_goal[:, :3, 3], axis=-1)
    rotation = rotation_distance(X_rows[:, :3, :3], X_goal[:, :3, :3])
    q_rows = np.where(rows[..., None], solution.q, 0.0)
    joint_error = np.max(np.abs(wrap_angle(q_rows - q_true[:, None, :])), axis=-1)
    nearest = np.min(np.where(rows, joint_error, np.inf), axis=-1)
    return {
        "analytic_us_per_pose": float(np.median(per_call) * 1e6),
        "analytic_us_per_pose_mean": float(np.mean(per_call) * 1e6),
        "analytic_batch_poses_per_s": float(n / batch_s),
        "analytic_solutions": int(rows.sum()),
        "analytic_solutions_within_limits": int(solution.within_limits.sum()),
        "max_position_error_m": float(position.max(initial=0.0)),
        "max_rotation_error_rad": float(rotation.max(initial=0.0)),
        "roundtrip_max_joint_error_rad": float(nearest.max(initial=0.0)),
    }


def _summarise(results: list[NumericIKResult], seconds: FloatArray) -> dict[str, float]:
    """Mean time, success rates and worst fk error of the successful solves of one baseline.

    ``verified_success_rate`` counts the solves that report success and whose pose our ``fk``
    confirms within :data:`TOLERANCE` in position [m] and rotation [rad].
    """
    ok = [r for r in results if r.success]
    verified = [r for r in ok if max(r.position_error, r.rotation_error) <= TOLERANCE]
    return {
        "us_per_pose": float(np.mean(seconds) * 1e6),
        "success_rate": len(ok) / len(results),
        "verified_success_rate": len(verified) / len(results),
        "max_position_error_m": max((r.position_error for r in ok), default=0.0),
        "max_rotation_error_rad": max((r.rotation_error for r in ok), default=0.0),
    }


def _numeric(X: FloatArray) -> tuple[dict[str, object], float]:
    """Time the damped-least-squares baseline, one pose per call; also its us per pose."""
    dls_ik(X[0])  # warm-up, not timed
    results: list[NumericIKResult] = []
    seconds = np.empty(X.shape[0])
    for i in range(X.shape[0]):
        start = time.perf_counter()
        results.append(dls_ik(X[i]))
        seconds[i] = time.perf_counter() - start
    summary = _summarise(results, seconds)
    iterations = [r.iterations for r in results if r.iterations is not None]
    start_q = ", ".join(f"{v:g}" for v in Q_START)
    return {
        "numeric_baseline": NUMERIC_BASELINE,
        "numeric_start": f"q = ({start_q}) rad",
        "numeric_us_per_pose": summary["us_per_pose"],
        "numeric_success_rate": summary["success_rate"],
        "numeric_iterations_median": float(np.median(iterations)),
        "numeric_max_position_error_m": summary["max_position_error_m"],
        "numeric_max_rotation_error_rad": summary["max_rotation_error_rad"],
        "numeric_tolerance": TOLERANCE,
        "numeric_max_iterations": MAX_ITERATIONS,
    }, summary["us_per_pose"]


def _trac_ik(X: FloatArray) -> tuple[dict[str, object], float | None]:
    """Time TRAC-IK, one pose per call, or say why it is unavailable; also its us per pose."""
    try:
        solver = TracIK()
    except BaselineUnavailableError as error:
        return {"trac_ik_available": False, "trac_ik_reason": str(error)}, None
    solver.solve(X[0])  # warm-up, not timed
    results: list[NumericIKResult] = []
    seconds = np.empty(X.shape[0])
    for i in range(X.shape[0]):
        start = time.perf_counter()
        results.append(solver.solve(X[i]))
        seconds[i] = time.perf_counter() - start
    summary = _summarise(results, seconds)
    return {
        "trac_ik_available": True,
        "trac_ik_us_per_pose": summary["us_per_pose"],
        "trac_ik_success_rate": summary["success_rate"],
        "trac_ik_verified_success_rate": summary["verified_success_rate"],
        "trac_ik_max_position_error_m": summary["max_position_error_m"],
        "trac_ik_max_rotation_error_rad": summary["max_rotation_error_rad"],
        "trac_ik_tolerance": solver.epsilon,
        "trac_ik_timeout_s": solver.timeout_s,
        "trac_ik_solve_type": solver.solve_type,
    }, summary["us_per_pose"]


def run_ik_benchmark(
    *, poses: int = 10_000, seed: int = 0, numeric_poses: int = 500
) -> dict[str, object]:
    """Benchmark the closed-form IK against damped least squares and TRAC-IK.

    Timings use :func:`time.perf_counter` around one call each. ``analytic_us_per_pose`` is the
    median over poses of one ``ik(X[i], psi[i])`` call (all 8 solutions) [us];
    ``analytic_batch_poses_per_s`` is one ``ik(X, psi)`` call on every pose [1/s]. Accuracy is the
    worst position [m] and rotation [rad] error of ``fk`` over every non-NaN row, and the worst
    over poses of the smallest wrapped joint distance [rad] from the 8 rows to the drawn q. The
    baselines' times are means over their successful and failed calls [us]; their speedups are
    ``baseline us per pose / analytic us per pose``. Their ``max_*_error`` fields check the
    successful solves with our ``fk``, and ``trac_ik_verified_success_rate`` counts the TRAC-IK
    successes that meet 1e-10 m and 1e-10 rad by our ``fk`` (KDL treats rotations below about
    1e-6 rad as zero, so TRAC-IK reports success with rotation errors up to about 1e-6 rad).
    ``numeric_iterations_median`` is over all calls.

    Args:
        poses: Number of random poses for the analytic solver.
        seed: Seed of the numpy random generator that draws the joint vectors.
        numeric_poses: How many of the first poses the numeric baselines solve.

    Returns:
        A JSON-serialisable dict of plain floats, ints, strings and bools (and the ``machine``
        dict); ``trac_ik_available`` is False with ``trac_ik_reason`` when pytracik cannot run.

    Raises:
        BenchmarkValueError: ``poses`` or ``numeric_poses`` is not positive, or
            ``numeric_poses > poses``.
    """
    if poses < 1 or not 1 <= numeric_poses <= poses:
        raise BenchmarkValueError(
            f"need poses >= 1 and 1 <= numeric_poses <= poses, got {poses=} {numeric_poses=}"
        )
    rng = np.random.default_rng(seed)
    q_true = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(poses, iiwa14.N_JOINTS))
    X = fk(q_true)
    psi = arm_angle(q_true)

    analytic = _analytic(X, psi, q_true)
    numeric, numeric_us = _numeric(X[:numeric_poses])
    trac, trac_us = _trac_ik(X[:numeric_poses])
    analytic_us = analytic["analytic_us_per_pose"]
    report: dict[str, object] = {"poses": poses, "seed": seed, "numeric_poses": numeric_poses}
    report.update(analytic)
    report.update(numeric)
    report["speedup"] = numeric_us / analytic_us
    report.update(trac)
    if trac_us is not None:
        report["trac_ik_speedup"] = trac_us / analytic_us
    report["machine"] = machine_info()
    return report
