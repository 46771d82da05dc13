"""The coarse search: closed-form checks of |q4|, failure diagnosis, and the arm-angle DP."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import BoolArray, FloatArray
from trocar.geometry.so3 import wrap_angle
from trocar.kinematics import dexterity
from trocar.rcm.pivot.types import REASONS, FailureKind, JointPath, PivotOptions
from trocar.robots import iiwa14


def elbow_problem(q4: FloatArray, options: PivotOptions) -> tuple[int, FailureKind, str] | None:
    """First sample whose ``|q4|`` rules out every arm angle, with the kind and the reason."""
    unreachable = ~np.isfinite(q4)
    stretched = q4 < options.singular_margin
    limit = q4 > iiwa14.Q_MAX[3] - options.limit_margin
    bad = unreachable | stretched | limit
    if not bad.any():
        return None
    k = int(np.flatnonzero(bad)[0])
    if unreachable[k]:
        return k, "out_of_reach", REASONS["out_of_reach"]
    if stretched[k]:
        degrees = np.rad2deg(q4[k])
        return k, "singular", f"the arm must stretch to |q4| = {degrees:.2f} deg (singular)"
    return (
        k,
        "joint_limit",
        f"the elbow must bend past its limit (|q4| = {np.rad2deg(q4[k]):.1f} deg)",
    )


def diagnose(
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


def dynamic_program(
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


def objective(path: JointPath, options: PivotOptions) -> float:
    """J of a joint path on its own samples: mean dexterity minus the arm-angle travel penalty."""
    mean_dexterity = float(dexterity(path.q) @ grid_weights(path.s))
    return mean_dexterity - options.smoothness * float(np.abs(np.diff(path.psi)).sum())


def grid_weights(s: FloatArray) -> FloatArray:
    """Trapezoid weights of samples s in [0, 1]."""
    w = np.zeros_like(s)
    d = np.diff(s)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w
