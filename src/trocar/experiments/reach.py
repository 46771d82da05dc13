"""Port placement: which candidate ports reach a target region under the RCM with the elbow up.

Candidate ports lie on the phantom's outer surface (:func:`candidate_ports`): points of the top
edges of its cross-section (:func:`trocar.robots.scene.phantom_profile`) at several positions
along world x, each with the frame of the paper's ports (a rotation about world x, z the outward
normal). The target region is a set of points inside the body in W (the scenario's tip path,
:func:`path_targets`, or a box).

A target point ``p`` is reached from a port ``O_F`` when the tip can sit at ``p`` with the shaft
through ``O_F`` (the direction ``p - O_F``), the insertion ``|p - O_F|`` at most the instrument's
``max_insertion``, the pivot angle from the port axis within the opening's
:data:`~trocar.robots.scene.PORT_TILT_MAX`, and a closed-form IK solution
(:func:`trocar.kinematics.ik`) for some tool roll (:data:`ROLLS`) and arm angle (:data:`PSI`)
inside the pivot planner's joint bounds with the elbow up
(:func:`trocar.rcm.pivot.types.joint_bounds`). Its dexterity is the best ``D = L_q M``
(:func:`trocar.kinematics.dexterity`) over those solutions; 0 when not reached.

The robot base is the scene's (:data:`~trocar.robots.scene.X_WB`) unless another base position
is given (:func:`base_pose`; the ``ports`` study's grid of bases). Only the kinematics are
checked: the arm's collisions with the table, the patient and itself are not.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import make_pose
from trocar.geometry.so3 import rot_x
from trocar.kinematics import dexterity, ik
from trocar.rcm.frames import flange_target, tool_rotation
from trocar.rcm.pivot.types import PivotOptions, joint_bounds
from trocar.robots import scene
from trocar.scenario import Scenario

#: Tool rolls about the shaft tried at each target point [rad].
ROLLS = np.deg2rad([0.0, 90.0, 180.0, 270.0])
#: Arm angles tried [rad].
PSI = np.linspace(-np.pi, np.pi, 36, endpoint=False)


def candidate_ports(n_x: int = 10, n_arc: int = 12) -> FloatArray:
    """``n_x * n_arc`` candidate ports ``(x, y, z, rotation about world x)`` on the phantom.

    ``n_arc`` points spread evenly by arc length over the top edges of the cross-section (the
    edges between the side walls, 30 mm kept from each end), at ``n_x`` positions along world x
    (40 mm kept from each end of the phantom).
    """
    vertices, angles = scene.phantom_profile()
    top = range(1, len(angles) - 1)
    lengths = np.array([np.linalg.norm(vertices[i + 1] - vertices[i]) for i in top])
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    s = np.linspace(0.03, cumulative[-1] - 0.03, n_arc)
    points = []
    for arc in s:
        k = int(np.clip(np.searchsorted(cumulative, arc, side="right") - 1, 0, len(lengths) - 1))
        i = k + 1
        u = (arc - cumulative[k]) / lengths[k]
        y, z = vertices[i] + u * (vertices[i + 1] - vertices[i])
        points.append((y, z, angles[i]))
    xs = np.linspace(scene.PHANTOM_X[0] + 0.04, scene.PHANTOM_X[1] - 0.04, n_x)
    return np.array([(x, y, z, a) for x in xs for (y, z, a) in points])


def port_pose(port: FloatArray) -> FloatArray:
    """``X_WF`` of a candidate ``(x, y, z, rotation about world x)``."""
    return make_pose(rot_x(float(port[3])), np.asarray(port[:3], dtype=np.float64))


def path_targets(scenario: Scenario, n: int = 21) -> FloatArray:
    """``n`` points of the scenario's tip path in W (its port's frame), (n, 3) [m]."""
    p_F = scenario.path.position(np.linspace(0.0, 1.0, n))
    X_WF = scenario.port.X_WF
    return np.asarray(p_F @ X_WF[:3, :3].T + X_WF[:3, 3])


def box_targets(lo: FloatArray, hi: FloatArray, n: int = 4) -> FloatArray:
    """A grid of ``n`` points per axis in the box [lo, hi] in W, (n^3, 3) [m]."""
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def reach_points(
    X_WF: FloatArray,
    targets_W: FloatArray,
    X_ET: FloatArray,
    max_insertion: float,
    X_WB: FloatArray = scene.X_WB,
) -> tuple[FloatArray, FloatArray]:
    """The best dexterity of each target point from one port, and the joints that give it.

    Args:
        X_WF: The port's frame (4, 4) in W.
        targets_W: Target points (n, 3) [m] in W.
        X_ET: Tip frame in the flange frame (4, 4).
        max_insertion: Deepest tip distance from the port [m].
        X_WB: The robot base's pose (4, 4) in W (the scene's by default).

    Returns:
        The dexterity (n,) (0 where the point is not reached, see the module docstring) and the
        joint positions (n, 7) [rad] of the best solution (NaN where not reached).
    """
    p_F = (targets_W - X_WF[:3, 3]) @ X_WF[:3, :3]
    depth = np.linalg.norm(p_F, axis=1)
    inside = p_F[:, 2] < 0.0
    tilt = np.arccos(np.clip(-p_F[:, 2] / np.maximum(depth, 1e-12), -1.0, 1.0))
    geometric = inside & (depth <= max_insertion) & (tilt <= scene.PORT_TILT_MAX)
    best = np.zeros(len(p_F))
    joints = np.full((len(p_F), 7), np.nan)
    lo, hi = joint_bounds(PivotOptions(elbow_up=True))
    for k in np.flatnonzero(geometric):
        R_FT = tool_rotation(p_F[k], ROLLS)
        X_BE = flange_target(X_WF, np.broadcast_to(p_F[k], (len(ROLLS), 3)), R_FT, X_ET, X_WB)
        solution = ik(np.repeat(X_BE[:, None], len(PSI), axis=1), PSI[None, :])
        q = solution.q  # (rolls, psi, 8, 7)
        ok = np.all((q >= lo) & (q <= hi), axis=-1) & np.isfinite(q).all(axis=-1)
        if ok.any():
            candidates = q[ok]
            d = dexterity(candidates)
            best[k] = float(d.max())
            joints[k] = candidates[int(np.argmax(d))]
    return best, joints


def reach_from_port(
    X_WF: FloatArray,
    targets_W: FloatArray,
    X_ET: FloatArray,
    max_insertion: float,
    X_WB: FloatArray = scene.X_WB,
) -> dict[str, Any]:
    """Reachability and dexterity of the target points from one port (see the module docstring).

    Args:
        X_WF: The port's frame (4, 4) in W.
        targets_W: Target points (n, 3) [m] in W.
        X_ET: Tip frame in the flange frame (4, 4).
        max_insertion: Deepest tip distance from the port [m].
        X_WB: The robot base's pose (4, 4) in W (the scene's by default).

    Returns:
        ``reachable_fraction``, ``dexterity_min`` and ``dexterity_mean`` (over all target points,
        0 where unreached), ``dexterity_min_reached`` (over the reached ones, None if none),
        ``n_targets`` and ``n_reached``.
    """
    best, _ = reach_points(X_WF, targets_W, X_ET, max_insertion, X_WB)
    reached = best > 0.0
    return {
        "reachable_fraction": float(reached.mean()) if len(best) else 0.0,
        "dexterity_min": float(best.min()) if len(best) else 0.0,
        "dexterity_mean": float(best.mean()) if len(best) else 0.0,
        "dexterity_min_reached": float(best[reached].min()) if reached.any() else None,
        "n_targets": len(best),
        "n_reached": int(reached.sum()),
    }


def base_pose(position: FloatArray) -> FloatArray:
    """``X_WB`` of a robot base moved to ``position`` (3,) [m] in W, turned as the scene's."""
    X_WB = np.array(scene.X_WB)
    X_WB[:3, 3] = np.asarray(position, dtype=np.float64)
    return X_WB


__all__ = [
    "PSI",
    "ROLLS",
    "base_pose",
    "box_targets",
    "candidate_ports",
    "path_targets",
    "port_pose",
    "reach_from_port",
    "reach_points",
]
