"""``trocar bench study``: how a study scales from one worker to two.

``table1`` with ``runs`` physics runs of rp3b on a local cluster of 1 worker, then the same runs
(the same seeds, a fresh study directory) on 2 workers: ``wall_s_1``, ``wall_s_2`` (each from
the submission to the last gathered row, the cluster's start included),
``parallel_efficiency = wall_s_1 / (2 wall_s_2)`` and ``runs_failed`` (over both). Then one
rp3b physics run alone in this process: its ``real_time_factor`` (simulated time over the wall
time of the tick loop, as its summary reports it) and its wall time. Also: the 1-minute load
average before and after each study (``load_1min_1``, ``load_1min_2``: other processes on the
machine take cores from the workers), and ``series_identical``, whether every run wrote the
same time-series bytes on 1 and on 2 workers (same seeds, other processes).
"""

from __future__ import annotations

import filecmp
import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from trocar.experiments import table1
from trocar.experiments.execute import run_study
from trocar.experiments.spec import RunSpec
from trocar.experiments.studies import finish_study
from trocar.results.series import TIMESERIES


def run_study_benchmark(
    *, runs: int = 8, seed: int = 0, workdir: Path | None = None
) -> dict[str, Any]:
    """Measure ``table1`` on 1 and 2 workers and one physics run alone (see the module docstring).

    Args:
        runs: Physics runs of the study.
        seed: First seed.
        workdir: Where the study directories go (default a temporary directory, removed).

    Returns:
        One JSON-ready object (the keys of the module docstring, and the pooled pivoting RCM
        error of each study).
    """
    from trocar.scenario import load_scenario, resolve_scenario
    from trocar.task import run_scenario

    with tempfile.TemporaryDirectory(prefix="trocar-bench-study-") as tmp:
        root = Path(workdir) if workdir is not None else Path(tmp)
        result: dict[str, Any] = {"runs": runs, "seed": seed, "cores": os.cpu_count()}
        failed = 0
        for workers in (1, 2):
            spec = table1.define(runs=runs, seed=seed)
            load = os.getloadavg()[0]
            start = time.perf_counter()
            study = run_study(spec, root / f"table1-{workers}-workers", workers=workers)
            wall = time.perf_counter() - start
            result[f"load_1min_{workers}"] = [load, os.getloadavg()[0]]
            summary = finish_study(spec, study, wall_s=wall)
            failed += int(summary["runs_failed"])
            result[f"wall_s_{workers}"] = wall
            result[f"pivoting_{workers}"] = summary["results"]["pivoting"]["ours"]
            result[f"workers_used_{workers}"] = len(summary["workers"])
        result["parallel_efficiency"] = result["wall_s_1"] / (2.0 * result["wall_s_2"])
        result["runs_failed"] = failed
        result["series_identical"] = same_series(root, spec.runs)
        start = time.perf_counter()
        alone = run_scenario(
            load_scenario(resolve_scenario("rp3b")), mode="physics", out=root / "alone"
        )
        result["single_run_wall_s"] = time.perf_counter() - start
        result["real_time_factor"] = alone.summary.get("real_time_factor")
        result["single_run_status"] = alone.status
    result["goals"] = {"parallel_efficiency_min": 0.8, "table1_10_runs_wall_s_max": 240.0}
    return result


def same_series(root: Path, runs: Sequence[RunSpec]) -> bool:
    """Whether each run wrote the same ``timeseries.parquet`` bytes on 1 and on 2 workers."""
    one, two = (root / f"table1-{w}-workers" / "runs" for w in (1, 2))
    files = [(one / r.run_id / TIMESERIES, two / r.run_id / TIMESERIES) for r in runs]
    return all(a.is_file() and b.is_file() and filecmp.cmp(a, b, shallow=False) for a, b in files)


__all__ = ["run_study_benchmark", "same_series"]
