"""The pivot solver: from an RCM-exact tool motion to an elbow-up joint path of the iiwa.

Given a :class:`~trocar.rcm.motion.ToolMotion` in {F}, the port pose ``X_WF``, the base pose
``X_WB`` and the tip frame in the flange ``X_ET``, every s has one flange target ``X_BE(s)``
(:func:`~trocar.rcm.frames.flange_target`). The arm keeps one free parameter, the arm angle psi,
and one discrete choice, the global configuration gc. The solver

1. samples the motion coarsely (every ``coarse_step_m`` of tip travel) and solves the closed-form
   IK on a grid of ``psi_samples`` arm angles: every node (s_k, psi_j, gc) is feasible when it is
   inside the joint limits (less ``limit_margin``) and elbow-up (``|q2| <= pi/2``);
2. for every gc feasible at all s_k, finds by dynamic programming the psi sequence maximising

       J = integral_0^1 D(q(s, psi(s))) ds - smoothness * integral_0^1 |dpsi/ds| ds,

   with the dexterity ``D = L_q M`` (manipulability weighted by the joint-limit measure; the
   thesis' measure). The second term is the total travel of the elbow angle: unlike a squared
   rate it does not favour a constant psi merely because the grid is coarse. Steps are at most
   ``max_psi_step`` between samples, end values can be fixed; the gc with the largest J is kept
   (one gc for the whole motion);
3. smooths the psi sequence with a cubic smoothing spline, evaluates the exact IK on a fine grid
   (every ``fine_step_m`` of tip travel), and checks limits, elbow-up and joint continuity there;
4. densifies adaptively: the executor follows the cubic Hermite interpolant of q(sigma), sigma
   the tip's travel [m], through the stored samples (with dq/dsigma from the exact IK); wherever
   the RCM error of that interpolant, checked on a 10x finer grid, exceeds ``tolerance_m``, the
   interval is split.

Expected failures are returned as :class:`PivotSolution` with ``success=False``, the failing s
and a reason (out of reach, joint limit, only elbow-down solutions, no continuous path, singular).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator, make_smoothing_spline

from trocar.geometry.arrays import BoolArray, FloatArray, as_float_array
from trocar.geometry.se3 import invert_pose
from trocar.geometry.so3 import wrap_angle
from trocar.kinematics import GLOBAL_CONFIGURATIONS, dexterity, fk, ik, ik_configuration
from trocar.kinematics.redundancy import elbow_magnitude
from trocar.rcm.frames import flange_target
from trocar.rcm.metrics import rcm_error
from trocar.rcm.motion import ToolMotion
from trocar.robots import iiwa14

# Tip travel between the samples of the closed-form |q4| check [m].
_DENSE_STEP_M = 2.5e-4
# Largest joint change between stored samples [rad]; larger steps are sampled more densely.
_MAX_JOINT_STEP = 0.05

FailureKind = Literal[
    "out_of_reach",
    "joint_limit",
    "elbow_down",
    "no_continuous_path",
    "singular",
    "not_converged",
    "corridor",
]


@dataclass(frozen=True, slots=True)
class PivotOptions:
    """Settings of the pivot solver (SI units).

    Attributes:
        psi_samples: Arm angles on the search grid over [-pi, pi).
        coarse_step_m: Tip travel between samples of the search [m].
        min_coarse: Fewest search samples.
        fine_step_m: Tip travel between stored samples before densification [m].
        smoothness: Weight of the arm-angle travel ``integral |dpsi/ds| ds`` [1/rad] against
            the mean dexterity: 1 rad of elbow swing must buy this much mean dexterity.
        max_psi_step: Largest change of psi between consecutive search samples [rad].
        limit_margin: Distance kept from every joint limit [rad].
        singular_margin: Smallest ``|q2|``, ``|q4|``, ``|q6|`` allowed [rad] (singularities).
        elbow_up: Require ``|q2| <= pi/2`` (the paper's elbow-up constraint).
        tolerance_m: Largest RCM error allowed for the interpolated trajectory [m].
        max_refinements: Rounds of densification before giving up.
        psi_mode: ``"optimal"`` (the objective above) or ``"constant"`` (the best single psi).
    """

    psi_samples: int = 60
    coarse_step_m: float = 0.0075
    min_coarse: int = 11
    fine_step_m: float = 0.002
    smoothness: float = 0.001
    max_psi_step: float = np.deg2rad(20.0)
    limit_margin: float = np.deg2rad(1.0)
    singular_margin: float = np.deg2rad(2.0)
    elbow_up: bool = True
    tolerance_m: float = 1e-9
    max_refinements: int = 12
    psi_mode: Literal["optimal", "constant"] = "optimal"


@dataclass(frozen=True, slots=True)
class JointPath:
    """Stored samples of a solved motion and the interpolant the executor follows.

    Attributes:
        s: Motion parameters of the samples, increasing from 0 to 1, shape (N,).
        sigma: Tip travel from the start [m], increasing, shape (N,).
        q: Joint positions [rad], (N, 7).
        dq_dsigma: Derivatives of q with respect to the tip travel [rad/m], (N, 7).
        psi: Arm angles [rad], (N,).
        gc: Global configuration signs of (q2, q4, q6), (3,).
        tip_F: Planned tip positions in {F} [m], (N, 3).
    """

    s: FloatArray
    sigma: FloatArray
    q: FloatArray
    dq_dsigma: FloatArray
    psi: FloatArray
    gc: FloatArray
    tip_F: FloatArray

    @property
    def length(self) -> float:
        """Total tip travel [m]."""
        return float(self.sigma[-1])

    def interpolant(self) -> CubicHermiteSpline:
        """The C1 cubic Hermite interpolant ``q(sigma)`` through the samples, sigma in [m]."""
        return CubicHermiteSpline(self.sigma, self.q, self.dq_dsigma, axis=0)

    def reversed(self) -> JointPath:
        """The same joint path traversed backwards."""
        return JointPath(
            s=1.0 - self.s[::-1],
            sigma=self.sigma[-1] - self.sigma[::-1],
            q=self.q[::-1].copy(),
            dq_dsigma=-self.dq_dsigma[::-1],
            psi=self.psi[::-1].copy(),
            gc=self.gc,
            tip_F=self.tip_F[::-1].copy(),
        )


@dataclass(frozen=True, slots=True)
class PivotSolution:
    """Result of :func:`solve_motion`.

    Attributes:
        success: Whether a joint path was found.
        path: The joint path (None on failure).
        reason: Empty on success, else what failed and where.
        failure: Kind of failure (None on success).
        failure_s: Motion parameter where it failed (None on success).
        objective: J of the executed path, evaluated on its stored samples (NaN on failure).
        rcm_check_max_m: Largest RCM error of the interpolant on the 10x grid [m].
        planning_time_s: Wall time of the solve [s].
    """

    success: bool
    path: JointPath | None
    reason: str
    failure: FailureKind | None
    failure_s: float | None
    objective: float
    rcm_check_max_m: float
    planning_time_s: float


@dataclass(frozen=True, slots=True)
class PortSetup:
    """Where the port and the robot are, and how the instrument sits in the hand.

    Attributes:
        X_WF: Fulcrum (port) pose in the world (4, 4).
        X_WB: Robot base pose in the world (4, 4).
        X_ET: Tip frame in the flange frame (4, 4), z along the shaft toward the tip.
    """

    X_WF: FloatArray
    X_WB: FloatArray
    X_ET: FloatArray

    def flange_targets(self, motion: ToolMotion, s: npt.ArrayLike) -> FloatArray:
        """Flange targets ``X_BE(s)`` (..., 4, 4) of a motion."""
        return flange_target(self.X_WF, motion.tip(s), motion.rotation(s), self.X_ET, self.X_WB)

    @property
    def fulcrum_B(self) -> FloatArray:
        """The trocar point in the base frame [m], (3,)."""
        return np.asarray((invert_pose(self.X_WB) @ self.X_WF)[:3, 3])

    def rcm_error_of(self, q: npt.ArrayLike) -> FloatArray:
        """RCM error [m] of joint configurations (..., 7) holding the instrument as ``X_ET``."""
        X_BT = fk(q) @ self.X_ET
        return rcm_error(self.fulcrum_B, X_BT[..., :3, 3], X_BT[..., :3, 2])


def _failure(kind: FailureKind, s: float, reason: str, start: float) -> PivotSolution:
    return PivotSolution(
        success=False,
        path=None,
        reason=reason,
        failure=kind,
        failure_s=float(s),
        objective=float("nan"),
        rcm_check_max_m=float("nan"),
        planning_time_s=time.perf_counter() - start,
    )


def joint_bounds(options: PivotOptions) -> tuple[FloatArray, FloatArray]:
    """Joint bounds of each global configuration, (8, 7) each.

    The joint limits less ``limit_margin``; ``|q2| <= pi/2`` when elbow-up is required; and
    ``|q_j| >= singular_margin`` for j = 2, 4, 6 on the side of the configuration's sign, which
    keeps the path away from the shoulder, elbow and wrist singularities where a fixed
    configuration's joints flip.
    """
    lo = np.tile(iiwa14.Q_MIN + options.limit_margin, (8, 1))
    hi = np.tile(iiwa14.Q_MAX - options.limit_margin, (8, 1))
    if options.elbow_up:
        lo[:, 1] = np.maximum(lo[:, 1], -np.pi / 2)
        hi[:, 1] = np.minimum(hi[:, 1], np.pi / 2)
    for joint, sign in zip((1, 3, 5), GLOBAL_CONFIGURATIONS.T, strict=True):
        lo[:, joint] = np.where(sign > 0, options.singular_margin, lo[:, joint])
        hi[:, joint] = np.where(sign < 0, -options.singular_margin, hi[:, joint])
    return lo, hi


def _elbow_problem(q4: FloatArray, options: PivotOptions) -> tuple[int, FailureKind, str] | None:
    """First sample whose ``|q4|`` rules out every arm angle, with the kind and the reason."""
    unreachable = ~np.isfinite(q4)
    stretched = q4 < options.singular_margin
    limit = q4 > iiwa14.Q_MAX[3] - options.limit_margin
    bad = unreachable | stretched | limit
    if not bad.any():
        return None
    k = int(np.flatnonzero(bad)[0])
    if unreachable[k]:
        return k, "out_of_reach", _REASONS["out_of_reach"]
    if stretched[k]:
        degrees = np.rad2deg(q4[k])
        return k, "singular", f"the arm must stretch to |q4| = {degrees:.2f} deg (singular)"
    return (
        k,
        "joint_limit",
        f"the elbow must bend past its limit (|q4| = {np.rad2deg(q4[k]):.1f} deg)",
    )


def _diagnose(
    s: FloatArray, reachable: BoolArray, within: BoolArray, feasible: BoolArray
) -> tuple[FailureKind, int]:
    """Why no gc is feasible at every sample: the first sample and the kind of the problem."""
    for k in range(s.size):
        if not reachable[k]:
            return "out_of_reach", k
        if not within[k].any():
            return "joint_limit", k
        if not feasible[k].any():
            return "elbow_down", k
    return "no_continuous_path", 0


_REASONS: dict[FailureKind, str] = {
    "out_of_reach": "the flange target is out of the arm's reach",
    "joint_limit": "every configuration and arm angle violates a joint limit",
    "elbow_down": "only elbow-down configurations are inside the joint limits",
    "no_continuous_path": "no single elbow-up configuration keeps a continuous arm angle",
    "singular": "the arm passes a singularity (a joint flips)",
    "not_converged": "densification did not reach the RCM tolerance",
    "corridor": "the arm angle leaves the joint bounds between search samples",
}


def _dynamic_program(
    value: FloatArray,
    psi: FloatArray,
    weights: FloatArray,
    options: PivotOptions,
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Best psi index sequences through (G, K, M) grids of node values (-inf where infeasible).

    ``psi`` (K, M) holds the arm angle of every node (a fixed end is a row of copies of one
    value). Maximises ``sum_k w_k value[k, j_k] - smoothness sum_k |psi_k - psi_(k-1)|`` over
    sequences with steps of at most ``max_psi_step``, for each of the G grids at once.

    Returns:
        The best total of each grid (G,) (-inf where none is feasible) and its index sequence
        (G, K).
    """
    G, K, M = value.shape
    best = value[:, 0] * weights[0]
    back = np.zeros((G, K, M), dtype=np.int64)
    transition = np.empty((M, M))
    for k in range(1, K):
        if k == 1 or k == K - 1 or not np.array_equal(psi[k - 1], psi[k - 2]):
            step = np.abs(wrap_angle(psi[k][None, :] - psi[k - 1][:, None]))
            transition = np.where(
                step <= options.max_psi_step + 1e-12, -options.smoothness * step, -np.inf
            )
        total = best[:, :, None] + transition[None]
        back[:, k] = np.argmax(total, axis=1)
        best = (
            np.take_along_axis(total, back[:, k][:, None, :], axis=1)[:, 0]
            + value[:, k] * weights[k]
        )
    end = np.argmax(best, axis=1)
    totals = best[np.arange(G), end]
    index = np.empty((G, K), dtype=np.int64)
    index[:, -1] = end
    for k in range(K - 1, 0, -1):
        index[:, k - 1] = back[np.arange(G), k, index[:, k]]
    return totals, index


def _objective(path: JointPath, options: PivotOptions) -> float:
    """J of a joint path on its own samples: mean dexterity minus the arm-angle travel penalty."""
    mean_dexterity = float(dexterity(path.q) @ _grid_weights(path.s))
    return mean_dexterity - options.smoothness * float(np.abs(np.diff(path.psi)).sum())


def _grid_weights(s: FloatArray) -> FloatArray:
    """Trapezoid weights of samples s in [0, 1]."""
    w = np.zeros_like(s)
    d = np.diff(s)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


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
        gc: Global configuration to use (3,), default the best feasible one.

    Returns:
        A :class:`PivotSolution`. When the fine check finds the arm angle leaving the bounds
        between search samples (a narrow corridor), the search is repeated up to twice with
        half the sample spacing and twice the arm-angle resolution.
    """
    start = time.perf_counter()
    opts = options or PivotOptions()
    solution = _solve(motion, setup, opts, psi_start, psi_end, gc, start)
    for _ in range(2):
        if solution.success or solution.failure != "corridor":
            break
        opts = replace(opts, coarse_step_m=opts.coarse_step_m / 2, psi_samples=2 * opts.psi_samples)
        solution = _solve(motion, setup, opts, psi_start, psi_end, gc, start)
    if solution.failure == "corridor":
        return replace(solution, failure="joint_limit")
    return solution


def _solve(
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
        max(opts.min_coarse, int(np.ceil(motion.path.length / _DENSE_STEP_M)) + 1)
    )
    q4 = elbow_magnitude(setup.flange_targets(motion, dense))
    problem = _elbow_problem(q4, opts)
    if problem is not None:
        k, kind, why = problem
        return _failure(kind, dense[k], f"{motion.name}: {why} at s = {dense[k]:.4f}", start)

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
        wanted = as_float_array(gc, "gc", trailing=(3,))
        candidates = GLOBAL_CONFIGURATIONS[(wanted == GLOBAL_CONFIGURATIONS).all(axis=1)]
    columns = [int(np.flatnonzero((c == GLOBAL_CONFIGURATIONS).all(axis=1))[0]) for c in candidates]
    usable = [c for c in columns if inside[:, :, c].any(axis=1).all()]
    if not usable:
        kind, k = _diagnose(
            s,
            np.asarray(solution.reachable.all(axis=1)),
            within[..., columns],
            inside[..., columns],
        )
        return _failure(kind, s[k], f"{motion.name}: {_REASONS[kind]} at s = {s[k]:.4f}", start)

    # 2. Dynamic programming over psi for every usable gc at once.
    weights = _grid_weights(s)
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
        totals, index = _dynamic_program(value, psi, weights, opts)
    g = int(np.argmax(totals))
    if not np.isfinite(totals[g]):
        return _failure(
            "no_continuous_path", 0.0, f"{motion.name}: {_REASONS['no_continuous_path']}", start
        )

    def refine(column: int, sequence: npt.NDArray[np.int64]) -> PivotSolution:
        psi_coarse = np.unwrap(psi[np.arange(K), sequence])
        if psi_start is not None:
            psi_coarse[0] = psi_start
        if psi_end is not None:
            psi_coarse[-1] = psi_end
        return _refine(motion, setup, opts, s, psi_coarse, column, start, psi_start, psi_end)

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


PsiFunction = Callable[[FloatArray], FloatArray]


def _psi_candidates(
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


def _refine(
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
    failure: PivotSolution | None = None
    for psi_of in _psi_candidates(s_coarse, psi_coarse, psi_start, psi_end):

        def solve_at(s_values: FloatArray, psi_of: PsiFunction = psi_of) -> FloatArray:
            targets = setup.flange_targets(motion, s_values)
            return ik_configuration(targets, psi_of(s_values), GLOBAL_CONFIGURATIONS[column])

        q = solve_at(s)
        ok = np.isfinite(q).all(axis=1) & np.all((q >= lo_c) & (q <= hi_c), axis=1)
        if ok.all():
            break
        k = int(np.flatnonzero(~ok)[0])
        failure = _failure(
            "corridor",
            s[k],
            f"{motion.name}: the arm angle leaves the joint bounds at s = {s[k]:.4f}",
            start,
        )
    else:
        assert failure is not None
        return failure
    # Fast but continuous joint motion (near a singularity) is resolved by sampling more densely;
    # a jump that survives halving the interval down to 1e-9 in s is a flip.
    for _ in range(40):
        jumps = np.abs(np.diff(q, axis=0)).max(axis=1)
        big = jumps > _MAX_JOINT_STEP
        if not big.any():
            break
        if np.diff(s)[big].min() < 1e-9:
            k = int(np.flatnonzero(big)[0])
            return _failure(
                "singular",
                s[k],
                f"{motion.name}: {_REASONS['singular']} near s = {s[k]:.4f}",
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
                objective=_objective(path, opts),
                rcm_check_max_m=float(error.max()),
                planning_time_s=time.perf_counter() - start,
            )
        mids = 0.5 * (s[:-1] + s[1:])[bad]
        s = np.sort(np.concatenate([s, mids]))
        q = solve_at(s)
    k = int(np.argmax(error))
    return _failure("not_converged", s[k], f"{motion.name}: {_REASONS['not_converged']}", start)
