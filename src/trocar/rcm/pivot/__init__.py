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

from trocar.rcm.pivot.solve import solve_motion
from trocar.rcm.pivot.types import (
    FailureKind,
    JointPath,
    PivotOptions,
    PivotSolution,
    PortSetup,
    joint_bounds,
)

__all__ = [
    "FailureKind",
    "JointPath",
    "PivotOptions",
    "PivotSolution",
    "PortSetup",
    "joint_bounds",
    "solve_motion",
]
