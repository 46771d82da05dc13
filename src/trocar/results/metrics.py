"""Per-sample task metrics from the simulated ground truth, and their statistics per phase.

Every metric is computed from the instrument body and the true trocar point as the simulation
reports them (:class:`~trocar.sim.GroundTruth`), never from commanded values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import manipulability
from trocar.rcm.metrics import rcm_error, rcm_error_components, wall_contact

#: Phases in which the shaft must pass through the trocar point.
RCM_PHASES = ("insertion", "pivot", "still", "pivot_reverse", "retraction")
#: Phases the paper calls "pivoting".
PIVOTING = ("pivot", "pivot_reverse")

#: The paper whose experiments trocar repeats and whose results it compares against.
PAPER = (
    "A. Karadimos, A. Tzes, N. Evangeliou and E. Dermatas, "
    '"Virtual Reality Simulation of a Robotic Laparoscopic Surgical System"'
)
#: The paper's Table I (Section IV, 10 runs), for comparison in summaries and reports.
PAPER_TABLE_I = {
    "pivoting_mean_m": 2.11e-6,
    "pivoting_std_m": 1.61e-6,
    "pivoting_n": 2309,
    "still_mean_m": 0.29e-6,
    "still_std_m": 0.29e-6,
    "still_n": 2696,
}


@dataclass(frozen=True, slots=True)
class SampleMetrics:
    """Metrics of every logged sample (n,) or (n, 3).

    Attributes:
        e_rcm: Fulcrum-to-shaft-line distance [m].
        e_y: Signed error component along the tool's first normal axis [m].
        e_z: Signed error component along the tool's second normal axis [m].
        e_s: Wall offset where the shaft crosses the wall plane [m].
        wall_force: Magnitude of the wall force lambda e_s [N].
        manipulability: Yoshikawa manipulability of the arm [-].
        tip_error: Distance of the tip from the planned tip [m] (NaN where none is planned).
    """

    e_rcm: FloatArray
    e_y: FloatArray
    e_z: FloatArray
    e_s: FloatArray
    wall_force: FloatArray
    manipulability: FloatArray
    tip_error: FloatArray


def sample_metrics(
    *,
    q: FloatArray,
    tip: FloatArray,
    axis: FloatArray,
    R_WT: FloatArray,
    X_WF: FloatArray,
    fulcrum: FloatArray,
    tip_ref: FloatArray,
    stiffness: float,
) -> SampleMetrics:
    """Compute :class:`SampleMetrics` from ground truth (world frame)."""
    e = rcm_error(fulcrum, tip, axis)
    e_y, e_z = rcm_error_components(fulcrum, tip, R_WT)
    wall = wall_contact(fulcrum, X_WF[:3, 2], tip, axis, stiffness)
    return SampleMetrics(
        e_rcm=e,
        e_y=e_y,
        e_z=e_z,
        e_s=wall.e_s,
        wall_force=np.linalg.norm(wall.force, axis=-1),
        manipulability=manipulability(q),
        tip_error=np.linalg.norm(tip - tip_ref, axis=-1),
    )


def statistics(values: npt.ArrayLike) -> dict[str, Any]:
    """``{"mean_m", "std_m", "max_m", "n"}`` of finite values (None for an empty set)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean_m": None, "std_m": None, "max_m": None, "n": 0}
    return {
        "mean_m": float(v.mean()),
        "std_m": float(v.std()),
        "max_m": float(v.max()),
        "n": int(v.size),
    }


def rcm_summary(e_rcm: FloatArray, phase: npt.NDArray[np.str_]) -> dict[str, Any]:
    """RCM statistics per phase, for "pivoting" (pivot + pivot_reverse), "still" and "all".

    "all" is every sample of the RCM-constrained phases (:data:`RCM_PHASES`); the approach,
    when the tool is still outside the port, is reported per phase only.
    """
    per_phase = {name: statistics(e_rcm[phase == name]) for name in dict.fromkeys(phase.tolist())}
    return {
        "pivoting": statistics(e_rcm[np.isin(phase, PIVOTING)]),
        "still": statistics(e_rcm[phase == "still"]),
        "all": statistics(e_rcm[np.isin(phase, RCM_PHASES)]),
        "per_phase": per_phase,
    }
