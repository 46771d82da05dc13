"""Refinement: a smooth arm angle, fine sampling, joint continuity and RCM densification."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator, make_smoothing_spline

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import GLOBAL_CONFIGURATIONS, ik_configuration
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot.search import objective
from trocar.rcm.pivot.types import (
    MAX_JOINT_STEP,
    REASONS,
    JointPath,
    PivotOptions,
    PivotSolution,
    PortSetup,
    failure,
    joint_bounds,
)

PsiFunction = Callable[[FloatArray], FloatArray]


def psi_candidates(
    s: FloatArray, psi: FloatArray, psi_start: float | None, psi_end: float | None
) -> list[PsiFunction]:
    """Arm-angle functions of s through the DP values, smoothest first; fixed ends are exact."""
    if np.ptp(psi) < 1e-12:
        value = float(psi[0])
        return [lambda x: np.full(np.shape(x), value)]
    candidates: list[PsiFunction] = []
    for lam in (1e-5, 1e-7):
        spline = make_smoothing_spline(s, psi, lam=lam)
        fix0 = 0.0 if psi_start is None else psi_start - float(spline(0.0))
        fix1 = 0.0 if psi_end is None else psi_end - float(spline(1.0))

        def smooth(x: FloatArray, f: Any = spline, a: float = fix0, b: float = fix1) -> FloatArray:
            x = np.asarray(x)
            return np.asarray(f(x) + a * (1.0 - x) + b * x)

        candidates.append(smooth)
    pchip = PchipInterpolator(s, psi)
    candidates.append(lambda x: np.asarray(pchip(x)))
    return candidates


def refine_motion(
    motion: ToolMotion,
    setup: PortSetup,
    opts: PivotOptions,
    s_coarse: FloatArray,
    psi_coarse: FloatArray,
    column: int,
    start: float,
    psi_start: float | None,
    psi_end: float | None,
) -> PivotSolution:
    """Smooth psi, sample finely, densify until the interpolant meets the RCM tolerance.

    The arm angle follows the smoothest of: a smoothing spline through the DP values, a lighter
    one, and the shape-preserving (PCHIP) interpolant of the DP values, whichever first keeps
    every fine sample inside the bounds (PCHIP does not overshoot the feasible DP nodes).
    """
    lo, hi = joint_bounds(opts)
    lo_c, hi_c = lo[column] - 1e-9, hi[column] + 1e-9
    n_fine = max(opts.min_coarse, int(np.ceil(motion.path.length / opts.fine_step_m)) + 1)
    s = motion.path.sample_by_arc_length(n_fine)
    h = 1e-6
    rejected: PivotSolution | None = None
    for psi_of in psi_candidates(s_coarse, psi_coarse, psi_start, psi_end):

        def solve_at(s_values: FloatArray, psi_of: PsiFunction = psi_of) -> FloatArray:
            targets = setup.flange_targets(motion, s_values)
            return ik_configuration(targets, psi_of(s_values), GLOBAL_CONFIGURATIONS[column])

        q = solve_at(s)
        ok = np.isfinite(q).all(axis=1) & np.all((q >= lo_c) & (q <= hi_c), axis=1)
        if ok.all():
            break
        k = int(np.flatnonzero(~ok)[0])
        rejected = failure(
            "corridor",
            s[k],
            f"{motion.name}: the arm angle leaves the joint bounds at s = {s[k]:.4f}",
            start,
        )
    else:
        assert rejected is not None
        return rejected
    # Fast but continuous joint motion (near a singularity) is resolved by sampling more densely;
    # a jump that survives halving the interval down to 1e-9 in s is a flip.
    for _ in range(40):
        jumps = np.abs(np.diff(q, axis=0)).max(axis=1)
        big = jumps > MAX_JOINT_STEP
        if not big.any():
            break
        if np.diff(s)[big].min() < 1e-9:
            k = int(np.flatnonzero(big)[0])
            return failure(
                "singular",
                s[k],
                f"{motion.name}: {REASONS['singular']} near s = {s[k]:.4f}",
                start,
            )
        s = np.sort(np.concatenate([s, 0.5 * (s[:-1] + s[1:])[big]]))
        q = solve_at(s)
    for _ in range(opts.max_refinements):
        s_lo = np.clip(s - h, 0.0, 1.0)
        s_hi = np.clip(s + h, 0.0, 1.0)
        dq_ds = (solve_at(s_hi) - solve_at(s_lo)) / (s_hi - s_lo)[:, None]
        sigma = motion.path.arc_length(s)
        path = JointPath(
            s=s,
            sigma=sigma,
            q=q,
            dq_dsigma=dq_ds / np.linalg.norm(motion.path.derivative(s), axis=1)[:, None],
            psi=psi_of(s),
            gc=GLOBAL_CONFIGURATIONS[column],
            tip_F=motion.tip(s),
        )
        weights = np.linspace(0.0, 1.0, 11)[None, 1:-1]
        fine = (sigma[:-1, None] + np.diff(sigma)[:, None] * weights).ravel()
        error = setup.rcm_error_of(path.interpolant()(fine)).reshape(s.size - 1, 9).max(axis=1)
        bad = error > opts.tolerance_m
        if not bad.any():
            return PivotSolution(
                success=True,
                path=path,
                reason="",
                failure=None,
                failure_s=None,
                objective=objective(path, opts),
                rcm_check_max_m=float(error.max()),
                planning_time_s=time.perf_counter() - start,
            )
        mids = 0.5 * (s[:-1] + s[1:])[bad]
        s = np.sort(np.concatenate([s, mids]))
        q = solve_at(s)
    k = int(np.argmax(error))
    return failure("not_converged", s[k], f"{motion.name}: {REASONS['not_converged']}", start)
