"""The whole-task keys of ``trocar bench vision``'s dynamic part, from rows of known values."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from trocar.bench.vision_tasks import summarise


def _row(seed: int, **values: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "seed": seed,
        "status": "success",
        "pick_status": "success",
        "ibvs_converged": True,
        "ibvs_time_s": 0.5 + 0.1 * seed,
        "ibvs_final_error_px": 1.0,
        "grasp_success": True,
        "grasp_offset_m": 1e-4 * (seed + 1),
        "grasp_yaw_offset_rad": 1e-3,
        "whole_task": True,
        "task_held": True,
        "slip_max_m_to_retraction": 7e-4,
        "pivot_rcm_mean_m": 5e-8,
        "pivot_rcm_max_m": 3e-7,
        "mujoco_warnings": 0,
        "wall_s": 40.0,
    }
    row.update(values)
    return row


def test_a_task_that_fails_after_the_pick_counts_as_a_pick_but_not_as_a_task() -> None:
    rows = [
        _row(0),
        _row(1, pivot_rcm_mean_m=7e-8, pivot_rcm_max_m=9e-7, slip_max_m_to_retraction=2e-3),
        _row(2, status="failed", task_held=False, pivot_rcm_mean_m=None, pivot_rcm_max_m=None),
        _row(3, status="failed", pick_status="failed", grasp_success=False, task_held=False),
    ]
    truth = {"status": "success", "pivot_rcm_mean_m": 5.6e-8, "pivot_rcm_max_m": 3.3e-7}
    result = summarise(rows, truth)
    assert result["picks"] == 4
    assert result["pick_success_rate"] == pytest.approx(0.75)
    assert result["task_runs"] == 4
    assert result["task_success_rate"] == pytest.approx(0.5)
    # The mean over the runs of each run's pivoting mean; None (no pivot ran) is left out.
    assert result["task_pivot_rcm_mean_m"] == pytest.approx(np.mean([5e-8, 7e-8, 5e-8]))
    assert result["task_pivot_rcm_mean_max_m"] == pytest.approx(7e-8)
    assert result["task_pivot_rcm_max_m"] == pytest.approx(9e-7)
    assert result["task_slip_max_m"] == pytest.approx(2e-3)
    assert result["task_mujoco_warnings"] == 0
    assert result["ground_truth_pivot_rcm_mean_m"] == pytest.approx(5.6e-8)
    assert result["ground_truth_status"] == "success"
    assert result["grasp_offset_max_m"] == pytest.approx(4e-4)


def test_pick_only_rows_have_no_task_figures() -> None:
    rows = [_row(k, whole_task=False, pick_status=None) for k in range(3)]
    rows[1]["status"] = "failed"
    result = summarise(rows)
    assert result["pick_success_rate"] == pytest.approx(2 / 3)
    assert result["task_runs"] == 0
    assert result["task_success_rate"] is None
    assert result["task_pivot_rcm_mean_m"] is None
    assert result["ground_truth_pivot_rcm_mean_m"] is None


def test_each_placement_is_compared_with_its_ground_truth_pick() -> None:
    def truth(mean: float | None, held: bool = True) -> dict[str, Any]:
        return {"task_held": held, "pivot_rcm_mean_m": mean, "pivot_rcm_max_m": 4e-7}

    rows = [
        _row(0, ground_truth=truth(5e-8)),
        _row(1, pivot_rcm_mean_m=9e-8, ground_truth=truth(6e-8)),
        _row(2, ground_truth=truth(None, held=False)),
        _row(3),
    ]
    result = summarise(rows)
    assert result["ground_truth_task_runs"] == 3
    assert result["ground_truth_task_success_rate"] == pytest.approx(2 / 3)
    assert result["ground_truth_task_pivot_rcm_mean_m"] == pytest.approx(5.5e-8)
    assert result["ground_truth_task_pivot_rcm_max_m"] == pytest.approx(4e-7)
    # 5e-8 / 5e-8 and 9e-8 / 6e-8; the placement whose ground-truth task did not pivot is left out.
    assert result["task_pivot_rcm_mean_ratio_max"] == pytest.approx(1.5)
