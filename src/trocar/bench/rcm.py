"""Benchmark of the pivot solver: planning time per path type and success on random tasks.

Random pivot tasks draw a port (F1..F4), a path type and a path whose tip stays 0.03-0.15 m from
the fulcrum inside a cone of at most 40 deg about the port axis. Whether a task is **reachable**
is decided without the planner, from the closed-form feasible arm-angle intervals
(:func:`~trocar.kinematics.psi_feasible`): a task is reachable when one global configuration
has, at every one of ``check_samples`` samples along the path (by arc length), a non-empty set of
arm angles inside the planner's bounds (joint limits less the margin, elbow-up, away from the
singular q2, q4, q6 = 0), and the sets of consecutive samples overlap (a corridor in psi). As
``|q4|`` does not depend on psi, it is checked every 0.25 mm of tip travel in closed form. The
success rate is the planner's success among reachable tasks.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import GLOBAL_CONFIGURATIONS, psi_feasible, warm_up
from trocar.kinematics.redundancy import elbow_magnitude
from trocar.rcm.frames import tool_in_flange
from trocar.rcm.motion import ToolMotion
from trocar.rcm.paths import (
    Arc,
    Bezier,
    BSpline,
    Circle,
    Helix,
    HermiteSpline,
    Line,
    TipPath,
    rp3b_line,
)
from trocar.rcm.pivot import PivotOptions, PortSetup, joint_bounds, solve_motion
from trocar.robots import scene

#: Default grasp of the scenarios: tip and shaft direction in the flange frame.
TIP_IN_FLANGE = (-0.49, 0.0, 0.095)
SHAFT_IN_FLANGE = (-1.0, 0.0, 0.0)
MIN_DEPTH, MAX_DEPTH = 0.03, 0.15
MAX_CONE = np.deg2rad(40.0)


def default_setup(port: int = 1) -> PortSetup:
    """The scene's port ``F<port+1>``, its robot base and the default grasp."""
    return PortSetup(
        X_WF=np.asarray(scene.X_WF[port]),
        X_WB=np.asarray(scene.X_WB),
        X_ET=tool_in_flange(TIP_IN_FLANGE, SHAFT_IN_FLANGE),
    )


def _cone_point(rng: np.random.Generator, depth: float, cone: float) -> FloatArray:
    theta = cone * np.sqrt(rng.uniform())
    phi = rng.uniform(-np.pi, np.pi)
    return depth * np.array(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), -np.cos(theta)]
    )


def _inside(path: TipPath) -> bool:
    p = path.position(np.linspace(0.0, 1.0, 201))
    r = np.linalg.norm(p, axis=1)
    angle = np.arccos(np.clip(-p[:, 2] / r, -1.0, 1.0))
    return bool((r >= MIN_DEPTH).all() and (r <= MAX_DEPTH).all() and (angle <= MAX_CONE).all())


def _random_path(kind: str, rng: np.random.Generator) -> TipPath:
    def point() -> FloatArray:
        return _cone_point(rng, rng.uniform(MIN_DEPTH, MAX_DEPTH), MAX_CONE)

    if kind == "line":
        return Line(point(), point())
    depth = rng.uniform(0.06, MAX_DEPTH - 0.01)
    radius = rng.uniform(0.005, 0.8 * depth * np.tan(MAX_CONE))
    center = np.array([0.0, 0.0, -depth]) + _cone_point(rng, 0.2 * radius, np.pi / 2) * [1, 1, 0]
    tilt = _cone_point(rng, 1.0, np.deg2rad(20.0)) * [1, 1, -1]
    if kind == "circle":
        return Circle(center, radius, normal=tilt, phase=rng.uniform(-np.pi, np.pi))
    if kind == "arc":
        sweep = rng.uniform(np.pi / 4, 1.5 * np.pi) * rng.choice([-1.0, 1.0])
        return Arc(center, radius, sweep=sweep, normal=tilt, phase=rng.uniform(-np.pi, np.pi))
    if kind == "helix":
        turns = rng.uniform(1.0, 3.0)
        pitch = rng.uniform(0.003, 0.015) * rng.choice([-1.0, 1.0])
        return Helix(center, radius, pitch=pitch, turns=turns, phase=rng.uniform(-np.pi, np.pi))
    points = np.array([point() for _ in range(4)])
    if kind == "bezier":
        return Bezier(*points)
    if kind == "bspline":
        return BSpline(points)
    tangents = (rng.normal(size=(2, 3)) * 0.03).clip(-0.05, 0.05)
    return HermiteSpline(points[[0, 3]], tangents)


PATH_KINDS = ("line", "circle", "arc", "helix", "hermite", "bezier", "bspline")


def random_task(rng: np.random.Generator) -> tuple[int, str, TipPath]:
    """A random port index, path kind and path inside the depth range and the cone."""
    port = int(rng.integers(0, 4))
    kind = str(rng.choice(PATH_KINDS))
    while True:
        path = _random_path(kind, rng)
        if _inside(path):
            return port, kind, path


def reachable(
    motion: ToolMotion, setup: PortSetup, options: PivotOptions, samples: int = 41
) -> bool:
    """The planner-independent reachability test of the module docstring."""
    lo, hi = joint_bounds(options)
    dense = motion.path.sample_by_arc_length(max(samples, int(motion.path.length / 2.5e-4) + 1))
    q4 = elbow_magnitude(setup.flange_targets(motion, dense))
    # Row 0 is gc (+, +, +): its q4 bounds are [singular margin, limit - margin].
    if not (np.isfinite(q4).all() and (q4 >= lo[0, 3]).all() and (q4 <= hi[0, 3]).all()):
        return False
    s = motion.path.sample_by_arc_length(samples)
    targets = setup.flange_targets(motion, s)
    for c, gc in enumerate(GLOBAL_CONFIGURATIONS):
        previous: FloatArray | None = None
        ok = True
        for X in targets:
            sets = psi_feasible(X, gc, q_min=lo[c], q_max=hi[c])
            if sets.size == 0:
                ok = False
                break
            if previous is not None and not _overlap(previous, sets):
                ok = False
                break
            previous = sets
        if ok:
            return True
    return False


def _overlap(a: FloatArray, b: FloatArray) -> bool:
    lo = np.maximum(a[:, None, 0], b[None, :, 0])
    hi = np.minimum(a[:, None, 1], b[None, :, 1])
    wraps = (a[:, 1].max() >= np.pi and b[:, 0].min() <= -np.pi) or (
        b[:, 1].max() >= np.pi and a[:, 0].min() <= -np.pi
    )
    return bool((lo <= hi).any() or wraps)


def _median_ms(fn: Callable[[], Any], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def reference_paths() -> dict[str, TipPath]:
    """One reachable path of each type at port F2 with the default grasp."""
    c = np.array([-0.03, 0.0, -0.1])
    return {
        "line": rp3b_line(),
        "circle": Circle(c, 0.03),
        "arc": Arc(c, 0.04, sweep=np.pi),
        "helix": Helix(c + np.array([0.0, 0.0, 0.02]), 0.03, pitch=-0.01, turns=2.0),
        "hermite": HermiteSpline(
            [[0, 0, -0.1], [0.02, 0.05, -0.11]], [[0.0, 0.05, 0], [0.05, 0, 0]]
        ),
        "bezier": Bezier([0, 0, -0.1], [0.02, 0.02, -0.1], [0.03, 0.04, -0.11], [0.0, 0.06, -0.1]),
        "bspline": BSpline(
            [[0, 0, -0.1], [0.02, 0.02, -0.1], [0.0, 0.04, -0.12], [0.02, 0.06, -0.1]]
        ),
    }


def run_rcm_benchmark(*, tasks: int = 1000, repeats: int = 20, seed: int = 0) -> dict[str, Any]:
    """Run the benchmark (see the module docstring) and return a JSON-serialisable dict.

    Args:
        tasks: Number of random pivot tasks.
        repeats: Plans per path type for the median planning time.
        seed: Seed of the random tasks.
    """
    warm_up()
    options = PivotOptions()
    setup = default_setup(1)
    per_type: dict[str, Any] = {}
    for kind, path in reference_paths().items():
        motion = ToolMotion(path)
        solution = solve_motion(motion, setup, options)
        per_type[kind] = {
            "success": solution.success,
            "reason": solution.reason,
            "plan_ms_median": _median_ms(partial(solve_motion, motion, setup, options), repeats),
            "length_m": path.length,
            "rcm_check_max_m": solution.rcm_check_max_m,
        }
    rp3b = ToolMotion(rp3b_line())
    rp3b_ms = _median_ms(partial(solve_motion, rp3b, setup, options), repeats)

    rng = np.random.default_rng(seed)
    setups = [default_setup(k) for k in range(4)]
    n_reachable = successes = unreachable_solved = 0
    plan_ms: list[float] = []
    rcm_max = 0.0
    failures: dict[str, int] = {}
    for _ in range(tasks):
        port, kind, path = random_task(rng)
        motion = ToolMotion(path)
        solution = solve_motion(motion, setups[port], options)
        plan_ms.append(solution.planning_time_s * 1e3)
        is_reachable = reachable(motion, setups[port], options)
        n_reachable += is_reachable
        if solution.success:
            rcm_max = max(rcm_max, solution.rcm_check_max_m)
            successes += is_reachable
            unreachable_solved += not is_reachable
        elif is_reachable:
            key = str(solution.failure)
            failures[key] = failures.get(key, 0) + 1
    return {
        "tasks": tasks,
        "seed": seed,
        "reachable": n_reachable,
        "success_rate": successes / n_reachable if n_reachable else None,
        "solved_although_unreachable": unreachable_solved,
        "failures_among_reachable": failures,
        "max_rcm_error_m": rcm_max,
        "plan_ms_median": float(np.median(plan_ms)),
        "plan_ms_p95": float(np.percentile(plan_ms, 95)),
        "rp3b_plan_ms": rp3b_ms,
        "per_path_type": per_type,
        "paper_rp3b_plan_ms": 1809.0,
        "paper_rp3b_reverse_plan_ms": 5356.6,
    }
