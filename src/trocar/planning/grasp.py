"""Top-down grasp of an instrument's handle: palm poses and their joint configurations.

Geometry (frames: W world, B robot base, E flange, H palm, I instrument). The
instrument lies on the table with its handle block ``[-0.05, 0.05] x [-0.025, 0.025] x
[-0.15, 0]`` in I. The hand comes from above: ``z_H`` points down (``-z_W``), ``y_H`` (the line
along which fingers 1-2 and finger 3 close toward each other) is the handle's 0.10 m width
``x_I`` made horizontal, and ``x_H = y_H x z_H`` runs along the handle, so fingers 1 and 2 touch
one side face 50 mm apart along the handle and finger 3 the other side face between them.

The Barrett knuckles put the proximal joints 0.05 m from the palm centre, exactly the handle's half
width, so the links cannot lie flat on the side faces: the fingertips pinch the side faces
(free-motion flex of about 1.1 rad), about 0.11 m below the palm face. The palm therefore stays
:attr:`GraspGeometry.gap` (default 0.085 m) above the handle top so that the tips meet the side
faces at about mid-height, and never touch the table. The grasp point is moved from the handle
centre toward the instrument's centre of mass (``handle_offset``) to shrink the gravity torque the
contacts must carry. Open fingers reach 0.164 m from the palm centre along ``y_H`` at palm height,
well above the neighbouring instruments (0.2 m apart, tops at the same height as this one); the
descent pre-shapes them (:data:`trocar.sim.grasp.PRESHAPE`) so that below the tops' height they
reach at most 0.09 m from it, clear of a neighbour turned toward the handle.

Joint configurations come from the closed-form IK over the arm angle psi: the same global
configuration and psi are used for the pregrasp, grasp and lift poses (continuity), restricted to
elbow-up, in-limit solutions, and the one with the largest joint-limit margin (smallest over the
three poses and the 7 joints, [rad]) wins; both hand yaws (``y_H = +-x_I``) are tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.kinematics import elbow_up, ik
from trocar.robots import bh282, iiwa14, instrument, scene


@dataclass(frozen=True, slots=True)
class GraspGeometry:
    """Options of the top-down handle grasp.

    Attributes:
        gap: Height of the palm face above the handle's top face at the grasp [m].
        handle_offset: Grasp point along ``z_I`` from the handle centre toward the shaft [m]
            (the fingers 1-2 pair spans +-0.0345 m about it, inside the 0.15 m handle).
        pregrasp_height: Height of the pregrasp above the grasp [m].
        lift_height: Height of the lift above the grasp [m].
        min_margin: Smallest accepted joint-limit margin [rad].
        n_psi: Arm angles tried, evenly spaced in [-pi, pi).
    """

    gap: float = 0.085
    handle_offset: float = 0.04
    pregrasp_height: float = 0.08
    lift_height: float = 0.10
    min_margin: float = 0.1
    n_psi: int = 72


@dataclass(frozen=True, slots=True)
class GraspPlan:
    """A planned top-down grasp; ``success`` False with a ``reason`` when no IK fits.

    Attributes:
        success: Whether joint configurations were found.
        reason: Why not ("" on success).
        X_WH: Palm poses at pregrasp, grasp and lift (3, 4, 4) [m].
        X_BE: The matching flange poses in the base frame (3, 4, 4) [m].
        q: Joint configurations at pregrasp, grasp and lift (3, 7) [rad] (NaN on failure).
        psi: The arm angle used [rad].
        gc: Signs of (q2, q4, q6) of the configuration used (3,).
        margin: Smallest distance of any joint to its limit over the three poses [rad].
    """

    success: bool
    reason: str
    X_WH: FloatArray
    X_BE: FloatArray
    q: FloatArray
    psi: float
    gc: FloatArray
    margin: float


def palm_poses(X_WI: npt.ArrayLike, geometry: GraspGeometry, *, yaw_sign: float) -> FloatArray:
    """Palm poses ``X_WH`` at pregrasp, grasp and lift for one of the two hand yaws.

    Args:
        X_WI: Instrument pose in the world (4, 4) [m].
        geometry: Grasp options.
        yaw_sign: +1 for ``y_H = x_I`` (horizontal part), -1 for ``y_H = -x_I``.

    Returns:
        Poses (3, 4, 4) [m].
    """
    X = as_float_array(X_WI, "X_WI", trailing=(4, 4))
    R_WI, p_WI = X[:3, :3], X[:3, 3]
    z_H = np.array([0.0, 0.0, -1.0])
    y_H = yaw_sign * R_WI[:, 0] * np.array([1.0, 1.0, 0.0])
    y_H /= np.linalg.norm(y_H)
    x_H = np.cross(y_H, z_H)
    p_grasp_I = instrument.P_I_HANDLE + np.array([0.0, 0.0, geometry.handle_offset])
    p_W = R_WI @ p_grasp_I + p_WI
    top = p_W[2] + 0.5 * float(np.abs(R_WI[2, :2]) @ instrument.HANDLE_SIZE[:2])
    poses = np.tile(np.eye(4), (3, 1, 1))
    heights = (geometry.pregrasp_height, 0.0, geometry.lift_height)
    for k, dz in enumerate(heights):
        poses[k, :3, :3] = np.column_stack([x_H, y_H, z_H])
        face = np.array([p_W[0], p_W[1], top + geometry.gap + dz])
        poses[k, :3, 3] = face - bh282.PALM_FACE_Z * z_H
    return poses


def plan_top_down_grasp(
    X_WI: npt.ArrayLike,
    *,
    geometry: GraspGeometry | None = None,
    like: npt.ArrayLike | None = None,
) -> GraspPlan:
    """Plan the top-down grasp of an instrument's handle (see the module docstring).

    For each hand yaw, arm angle psi and global configuration, the three flange poses
    ``X_BE = X_WB^-1 X_WH X_EH^-1`` are solved in closed form; a candidate is kept when all three
    are inside the joint limits and elbow up, scored by its margin
    ``min_k,i min(q_ki - q_min,i, q_max,i - q_ki)`` [rad].

    Args:
        X_WI: Instrument pose in the world (4, 4) [m] (e.g. ``World.tracker_pose``).
        geometry: Grasp options; default :class:`GraspGeometry`.
        like: A configuration (7,) [rad] whose elbow side (the sign of q4) the plan keeps, e.g.
            where the arm is: a move between opposite sides passes q4 = 0, the stretched elbow,
            where the manipulability is 0 (q6 = 0 is not singular for the 7-joint arm in
            general). Default: any side.

    Returns:
        The plan; ``success`` False when no candidate has a margin >= ``geometry.min_margin``.
    """
    g = geometry or GraspGeometry()
    sides = _sides(like)
    best: tuple[_Candidate, FloatArray] | None = None
    for yaw_sign in (1.0, -1.0):
        X_WH = palm_poses(X_WI, g, yaw_sign=yaw_sign)
        candidate = _best_configuration(X_WH, g.n_psi, sides)
        if best is None or candidate.margin > best[0].margin:
            best = (candidate, X_WH)
    assert best is not None
    c, X_WH = best
    reason = _margin_reason(c.margin, g.min_margin, "pregrasp, grasp and lift")
    q = np.full((3, 7), np.nan) if reason else c.q
    gc = np.zeros(3) if reason else c.gc
    return GraspPlan(not reason, reason, X_WH, c.X_BE, q, c.psi, gc, c.margin)


@dataclass(frozen=True, slots=True)
class PlacePlan:
    """A planned put-down of the held instrument; ``success`` False with a ``reason`` if no IK.

    Attributes:
        success: Whether joint configurations were found.
        reason: Why not ("" on success).
        X_WI: The instrument's pose at the release (4, 4) [m] (the target raised by
            ``release_height``).
        X_WH: Palm poses above the release, at the release and after it (3, 4, 4) [m].
        q: Joint configurations of those poses (3, 7) [rad] (NaN on failure).
        margin: Smallest distance of any joint to its limit over the three poses [rad].
    """

    success: bool
    reason: str
    X_WI: FloatArray
    X_WH: FloatArray
    q: FloatArray
    margin: float


def plan_place(
    X_WI_target: npt.ArrayLike,
    X_HI: npt.ArrayLike,
    *,
    release_height: float = 0.002,
    geometry: GraspGeometry | None = None,
    like: npt.ArrayLike | None = None,
) -> PlacePlan:
    """Plan putting the held instrument down at ``X_WI_target`` (e.g. where it was picked).

    The release pose holds the instrument ``release_height`` above the target with the grasp
    ``X_HI`` it has now (measured, so the slip so far is accounted for); the hand comes down to it
    from ``geometry.lift_height`` above and, opened, leaves ``geometry.pregrasp_height`` straight
    up. The three poses share one arm angle and global configuration, chosen as in
    :func:`plan_top_down_grasp`.

    Args:
        X_WI_target: Resting pose of the instrument to put it back at (4, 4) [m].
        X_HI: The instrument's pose in the palm frame now (4, 4) [m].
        release_height: Height above the target at which the hand opens [m] (>= 0).
        geometry: Heights and IK options; default :class:`GraspGeometry`.
        like: A configuration whose elbow side the plan keeps (see
            :func:`plan_top_down_grasp`); default any side.

    Returns:
        The plan.
    """
    g = geometry or GraspGeometry()
    X_target = as_float_array(X_WI_target, "X_WI_target", trailing=(4, 4)).reshape(4, 4)
    X_hand = as_float_array(X_HI, "X_HI", trailing=(4, 4)).reshape(4, 4)
    if not (np.isfinite(release_height) and release_height >= 0.0):
        raise TrocarError(f"release_height must be a finite value >= 0 [m], got {release_height}")
    X_release = X_target.copy()
    X_release[2, 3] += release_height
    X_WH = np.tile(X_release @ np.linalg.inv(X_hand), (3, 1, 1))
    X_WH[0, 2, 3] += g.lift_height
    X_WH[2, 2, 3] += g.pregrasp_height
    c = _best_configuration(X_WH, g.n_psi, _sides(like))
    reason = _margin_reason(c.margin, g.min_margin, "above, at and after the release")
    q = np.full((3, 7), np.nan) if reason else c.q
    return PlacePlan(not reason, reason, X_release, X_WH, q, c.margin)


@dataclass(frozen=True, slots=True)
class _Candidate:
    margin: float
    psi: float
    q: FloatArray
    gc: FloatArray
    X_BE: FloatArray


def _sides(like: npt.ArrayLike | None) -> float | None:
    """The sign of q4 of ``like`` (None: any)."""
    if like is None:
        return None
    q = as_float_array(like, "like", trailing=(iiwa14.N_JOINTS,)).reshape(iiwa14.N_JOINTS)
    return 1.0 if q[3] >= 0.0 else -1.0


def _best_configuration(X_WH: FloatArray, n_psi: int, sides: float | None = None) -> _Candidate:
    """The arm angle and configuration with the largest joint-limit margin over palm poses.

    For each arm angle psi and global configuration, the flange poses
    ``X_BE = X_WB^-1 X_WH X_EH^-1`` are solved in closed form; a candidate counts when all are
    inside the joint limits and elbow up (and, with ``sides``, has that sign of q4),
    scored by ``min_k,i min(q_ki - q_min,i, q_max,i - q_ki)`` [rad] (``-inf`` when none counts).
    """
    psi = np.linspace(-np.pi, np.pi, n_psi, endpoint=False)
    X_BE = np.linalg.inv(scene.X_WB) @ X_WH @ np.linalg.inv(bh282.X_EH)
    sol = ik(X_BE[:, None, :, :], psi[None, :])  # q: (poses, n_psi, 8, 7)
    ok = sol.within_limits.all(axis=0)  # (n_psi, 8)
    q = sol.q
    with np.errstate(invalid="ignore"):
        margin = np.minimum(q - iiwa14.Q_MIN, iiwa14.Q_MAX - q).min(axis=(0, 3))
        up = np.all(elbow_up(np.nan_to_num(q)), axis=0)
    allowed = np.ones(sol.gc.shape[0], dtype=np.bool_)
    if sides is not None:
        allowed = sol.gc[:, 1] == sides
    score = np.where(ok & up & allowed[None, :], margin, -np.inf)
    i, k = np.unravel_index(int(np.argmax(score)), score.shape)
    return _Candidate(float(score[i, k]), float(psi[i]), q[:, i, k], sol.gc[k].copy(), X_BE)


def _margin_reason(margin: float, min_margin: float, poses: str) -> str:
    if margin >= min_margin:
        return ""
    if not np.isfinite(margin):
        return f"no elbow-up IK solution inside the joint limits for {poses}"
    return f"best joint-limit margin {margin:.3f} rad < {min_margin} rad"


__all__ = [
    "GraspGeometry",
    "GraspPlan",
    "PlacePlan",
    "palm_poses",
    "plan_place",
    "plan_top_down_grasp",
]
