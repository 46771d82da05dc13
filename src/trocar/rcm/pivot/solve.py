"""The entry point :func:`solve_motion`: search, refine, retry with a finer grid."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import as_float_array
from trocar.kinematics import GLOBAL_CONFIGURATIONS, dexterity, ik
from trocar.kinematics.redundancy import elbow_magnitude
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot.refine import refine_motion
from trocar.rcm.pivot.search import diagnose, dynamic_program, elbow_problem, grid_weights
from trocar.rcm.pivot.types import (
    DENSE_STEP_M,
    REASONS,
    PivotOptions,
    PivotSolution,
    PortSetup,
    failure,
    joint_bounds,
)


def solve_motion(
    motion: ToolMotion,
    setup: PortSetup,
    options: PivotOptions | None = None,
    *,
    psi_start: float | None = None,
    psi_end: float | None = None,
    gc: npt.ArrayLike | None = None,
) -> PivotSolution:
    """Solve a tool motion into an elbow-up joint path with an optimised arm angle.

    Args:
        motion: The RCM-exact tool motion in {F}.
        setup: Port, base and instrument-in-hand poses.
        options: Solver settings (defaults: :class:`PivotOptions`).
        psi_start: Arm angle the path must start with [rad] (to join a previous motion).
        psi_end: Arm angle the path must end with [rad].
        gc: Global configuration to use (3,), default the best feasible one; a 0 entry leaves
            that sign free (e.g. ``(0, 1, 0)``: q4 > 0, either sign of q2 and q6).

    Returns:
        A :class:`PivotSolution`. When the fine check finds the arm angle leaving the bounds
        between search samples (a narrow corridor), the search is repeated up to twice with
        half the sample spacing and twice the arm-angle resolution.
    """
    start = time.perf_counter()
    opts = options or PivotOptions()
    solution = solve_once(motion, setup, opts, psi_start, psi_end, gc, start)
    for _ in range(2):
        if solution.success or solution.failure != "corridor":
            break
        opts = replace(opts, coarse_step_m=opts.coarse_step_m / 2, psi_samples=2 * opts.psi_samples)
        solution = solve_once(motion, setup, opts, psi_start, psi_end, gc, start)
    if solution.failure == "corridor":
        return replace(solution, failure="joint_limit")
    return solution


def solve_once(
    motion: ToolMotion,
    setup: PortSetup,
    opts: PivotOptions,
    psi_start: float | None,
    psi_end: float | None,
    gc: npt.ArrayLike | None,
    start: float,
) -> PivotSolution:
    """One search and refinement (see :func:`solve_motion`)."""
    lo, hi = joint_bounds(opts)

    # 0. |q4| does not depend on psi: check it densely first (cheap, closed form).
    dense = motion.path.sample_by_arc_length(
        max(opts.min_coarse, int(np.ceil(motion.path.length / DENSE_STEP_M)) + 1)
    )
    q4 = elbow_magnitude(setup.flange_targets(motion, dense))
    problem = elbow_problem(q4, opts)
    if problem is not None:
        k, kind, why = problem
        return failure(kind, dense[k], f"{motion.name}: {why} at s = {dense[k]:.4f}", start)

    # 1. Coarse search grid.
    K = max(opts.min_coarse, int(np.ceil(motion.path.length / opts.coarse_step_m)) + 1)
    s = motion.path.sample_by_arc_length(K)
    targets = setup.flange_targets(motion, s)
    grid = np.linspace(-np.pi, np.pi, opts.psi_samples, endpoint=False)
    psi = np.broadcast_to(grid, (K, opts.psi_samples)).copy()
    if psi_start is not None:
        psi[0] = psi_start
    if psi_end is not None:
        psi[-1] = psi_end
    solution = ik(targets[:, None], psi)
    q = solution.q
    inside = np.isfinite(q).all(-1) & np.all((q >= lo) & (q <= hi), axis=-1)  # (K, M, 8)
    within = solution.within_limits
    candidates = GLOBAL_CONFIGURATIONS
    if gc is not None:
        wanted = as_float_array(gc, "gc", trailing=(3,)).reshape(3)
        match = (wanted == 0.0) | (wanted == GLOBAL_CONFIGURATIONS)
        candidates = GLOBAL_CONFIGURATIONS[match.all(axis=1)]
    columns = [int(np.flatnonzero((c == GLOBAL_CONFIGURATIONS).all(axis=1))[0]) for c in candidates]
    usable = [c for c in columns if inside[:, :, c].any(axis=1).all()]
    if not usable:
        kind, k = diagnose(
            s,
            np.asarray(solution.reachable.all(axis=1)),
            within[..., columns],
            inside[..., columns],
        )
        return failure(kind, s[k], f"{motion.name}: {REASONS[kind]} at s = {s[k]:.4f}", start)

    # 2. Dynamic programming over psi for every usable gc at once.
    weights = grid_weights(s)
    nodes = inside[:, :, usable]
    value = np.full(nodes.shape, -np.inf)
    value[nodes] = dexterity(q[:, :, usable][nodes])
    value = np.moveaxis(value, 2, 0)
    free_ends = psi_start is None and psi_end is None
    sums = np.where(np.isfinite(value).all(axis=1), (value * weights[:, None]).sum(axis=1), -np.inf)
    constant_index = np.argmax(sums, axis=1)
    constant_totals = sums[np.arange(len(usable)), constant_index]
    if opts.psi_mode == "constant" and free_ends:
        totals, index = constant_totals, np.repeat(constant_index[:, None], K, axis=1)
    else:
        totals, index = dynamic_program(value, psi, weights, opts)
    g = int(np.argmax(totals))
    if not np.isfinite(totals[g]):
        return failure(
            "no_continuous_path", 0.0, f"{motion.name}: {REASONS['no_continuous_path']}", start
        )

    def refine(column: int, sequence: npt.NDArray[np.int64]) -> PivotSolution:
        psi_coarse = np.unwrap(psi[np.arange(K), sequence])
        if psi_start is not None:
            psi_coarse[0] = psi_start
        if psi_end is not None:
            psi_coarse[-1] = psi_end
        return refine_motion(motion, setup, opts, s, psi_coarse, column, start, psi_start, psi_end)

    result = refine(usable[g], index[g])
    # The DP works on coarse samples; on the executed path a constant arm angle can score
    # better. Compare on the fine path and keep the better, so "optimal" is never worse.
    c = int(np.argmax(constant_totals))
    varies = np.ptp(index[g]) > 0 or c != g
    if opts.psi_mode == "optimal" and free_ends and np.isfinite(constant_totals[c]) and varies:
        constant = refine(usable[c], np.full(K, constant_index[c]))
        if constant.success and (not result.success or constant.objective > result.objective):
            result = constant
    return result
