"""The keys of ``trocar bench vision``'s dynamic part, summed up from its rows.

:mod:`trocar.bench.vision_dynamic` runs the rows; here they become rates, servo times, grasp
offsets, and the whole task's success and RCM figures next to those of the ground-truth pick.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def summarise(
    rows: list[dict[str, Any]], truth: dict[str, Any] | None = None, *, note: str = ""
) -> dict[str, Any]:
    """The bench keys of rows (:func:`~trocar.bench.vision_dynamic.run_pick`) and a reference task.

    The task keys are None when no row ran the whole task; the ``ground_truth_`` keys are None
    without ``truth`` (:func:`~trocar.bench.vision_dynamic.reference_task`); ``note`` ends the
    ``pick_note``.
    """
    n = len(rows)
    times = np.array([r["ibvs_time_s"] for r in rows if r["ibvs_converged"]], dtype=float)
    finals = np.array([r["ibvs_final_error_px"] for r in rows if r["ibvs_converged"]], dtype=float)
    offsets = np.array([r["grasp_offset_m"] for r in rows if r["grasp_offset_m"] is not None])
    yaws = np.array(
        [r["grasp_yaw_offset_rad"] for r in rows if r["grasp_yaw_offset_rad"] is not None]
    )
    picked = [r["grasp_success"] and _pick_status(r) == "success" for r in rows]
    tasks = [r for r in rows if r.get("whole_task")]
    means = np.array([r["pivot_rcm_mean_m"] for r in tasks if r["pivot_rcm_mean_m"] is not None])
    peaks = np.array([r["pivot_rcm_max_m"] for r in tasks if r["pivot_rcm_max_m"] is not None])
    slips = np.array(
        [r["slip_max_m_to_retraction"] for r in tasks if r["slip_max_m_to_retraction"] is not None]
    )
    pairs = [r for r in tasks if "ground_truth" in r]
    truths = [r["ground_truth"] for r in pairs]
    truth_means = np.array([t["pivot_rcm_mean_m"] for t in truths if t["pivot_rcm_mean_m"]])
    truth_peaks = np.array([t["pivot_rcm_max_m"] for t in truths if t["pivot_rcm_max_m"]])
    ratios = np.array(
        [
            r["pivot_rcm_mean_m"] / r["ground_truth"]["pivot_rcm_mean_m"]
            for r in pairs
            if r["pivot_rcm_mean_m"] and r["ground_truth"]["pivot_rcm_mean_m"]
        ]
    )

    def stat(values: np.ndarray, fn: Callable[[np.ndarray], Any]) -> float | None:
        return float(fn(values)) if values.size else None

    ground = truth or {}
    return {
        "picks": n,
        "ibvs_success_rate": float(np.mean([r["ibvs_converged"] for r in rows])) if n else None,
        "ibvs_time_median_s": stat(times, np.median),
        "ibvs_time_p95_s": stat(times, lambda v: np.percentile(v, 95)),
        "ibvs_final_error_max_px": stat(finals, np.max),
        "pick_success_rate": float(np.mean(picked)) if n else None,
        "grasp_offset_mean_m": stat(offsets, np.mean),
        "grasp_offset_max_m": stat(offsets, np.max),
        "grasp_yaw_offset_mean_rad": stat(yaws, np.mean),
        "pick_wall_s_median": float(np.median([r["wall_s"] for r in rows])) if n else None,
        "task_runs": len(tasks),
        "task_success_rate": float(np.mean([r["task_held"] for r in tasks])) if tasks else None,
        "task_pivot_rcm_mean_m": stat(means, np.mean),
        "task_pivot_rcm_mean_max_m": stat(means, np.max),
        "task_pivot_rcm_max_m": stat(peaks, np.max),
        "task_slip_max_m": stat(slips, np.max),
        "task_mujoco_warnings": sum(r["mujoco_warnings"] for r in tasks) if tasks else None,
        "ground_truth_task_runs": len(truths),
        "ground_truth_task_success_rate": float(np.mean([t["task_held"] for t in truths]))
        if truths
        else None,
        "ground_truth_task_pivot_rcm_mean_m": stat(truth_means, np.mean),
        "ground_truth_task_pivot_rcm_max_m": stat(truth_peaks, np.max),
        "task_pivot_rcm_mean_ratio_max": stat(ratios, np.max),
        "ground_truth_status": ground.get("status"),
        "ground_truth_pivot_rcm_mean_m": ground.get("pivot_rcm_mean_m"),
        "ground_truth_pivot_rcm_max_m": ground.get("pivot_rcm_max_m"),
        "pick_note": (
            "the whole task after the pick on each placement (task_*), and picked on the true "
            "pose (ground_truth_task_*; task_pivot_rcm_mean_ratio_max: the largest ratio of a "
            "placement's pivoting means, vision over ground truth); ground_truth_pivot_*: the "
            "base scenario's own placement picked on the true pose"
            if tasks
            else "start pose and vision pick only (the task after the pick is not run)"
        )
        + (f"; {note}" if note else ""),
        "pick_runs": rows,
    }


def _pick_status(row: dict[str, Any]) -> str:
    """The pick phase's status of a row (rows of pick-only runs: the run's)."""
    status = row.get("pick_status")
    return str(row["status"] if status is None else status)


__all__ = ["summarise"]
