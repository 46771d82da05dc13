"""Options, results and the port setup of the pivot solver; joint bounds and failures."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicHermiteSpline

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose
from trocar.kinematics import GLOBAL_CONFIGURATIONS, fk
from trocar.rcm.frames import flange_target
from trocar.rcm.metrics import rcm_error
from trocar.rcm.motion import ToolMotion
from trocar.robots import iiwa14

# Tip travel between the samples of the closed-form |q4| check [m].
DENSE_STEP_M = 2.5e-4
# Largest joint change between stored samples [rad]; larger steps are sampled more densely.
MAX_JOINT_STEP = 0.05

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


def failure(kind: FailureKind, s: float, reason: str, start: float) -> PivotSolution:
    """A failed :class:`PivotSolution` at motion parameter s, timed from ``start``."""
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


REASONS: dict[FailureKind, str] = {
    "out_of_reach": "the flange target is out of the arm's reach",
    "joint_limit": "every configuration and arm angle violates a joint limit",
    "elbow_down": "only elbow-down configurations are inside the joint limits",
    "no_continuous_path": "no single elbow-up configuration keeps a continuous arm angle",
    "singular": "the arm passes a singularity (a joint flips)",
    "not_converged": "densification did not reach the RCM tolerance",
    "corridor": "the arm angle leaves the joint bounds between search samples",
}
