"""The dynamic part of ``trocar bench vision``: seeded physics tasks picked on vision.

Each run is the whole physics task of the base scenario (rp3b: home, the vision pick
(:class:`~trocar.task.phases.VisionPick`), transport, approach, insertion, pivot, still,
pivot_reverse, still, retraction, place, home) on a scenario with seeded random placements
(``[table] jitter_xy`` and ``jitter_yaw_deg``), a light scale drawn uniformly from
:data:`LIGHT_RANGE` and the instrument to pick taken in turn from the four (``whole_task`` False:
the start pose and the pick only). Per run it records the servo (converged, simulated time to the
tolerance, final pixel error), whether the grasp held and lifted the instrument, the grasp's
offset from the grasp planned on the simulator's true pose at the same instant, and, for the
whole task, whether it succeeded with the instrument held to the end (slip at most
:attr:`~trocar.sim.grasp.GraspOptions.max_slip_m` up to the retraction) and its RCM error while
pivoting. The same placements picked on the true pose (``ground_truth``) and the base
scenario's own placement picked on it give the RCM figures to compare with.

Keys (all from simulated ground truth): ``ibvs_success_rate``, ``ibvs_time_median_s``,
``ibvs_time_p95_s`` (over the converged servos), ``ibvs_final_error_max_px``,
``pick_success_rate`` (the pick phase succeeded: grasped and lifted), ``grasp_offset_mean_m``,
``grasp_offset_max_m``, ``grasp_yaw_offset_mean_rad``, ``pick_wall_s_median`` (the wall time
of each run, the whole task if it ran); for the whole task ``task_runs``, ``task_success_rate``
(the task succeeded and held the instrument to the end), ``task_pivot_rcm_mean_m`` (the mean over
the runs of each run's pivoting mean) and ``task_pivot_rcm_mean_max_m`` (the largest of them),
``task_pivot_rcm_max_m`` (the largest pivoting error of any run), ``task_mujoco_warnings`` (summed),
``task_slip_max_m`` (largest slip up to the retraction); ``ground_truth_task_runs``,
``ground_truth_task_success_rate``, ``ground_truth_task_pivot_rcm_mean_m`` / ``_max_m`` (the same
placements picked on the true pose) and ``task_pivot_rcm_mean_ratio_max`` (the largest ratio of a
placement's pivoting means, vision over ground truth); ``ground_truth_pivot_rcm_mean_m`` /
``_max_m`` and ``ground_truth_status`` (the base scenario's placement picked on the true pose);
and, per run, ``pick_runs``. The keys are computed by :func:`trocar.bench.vision_tasks.summarise`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from trocar.bench.vision_tasks import summarise
from trocar.results.metrics import rcm_summary
from trocar.robots import scene
from trocar.scenario import Scenario, load_scenario
from trocar.scenario.catalog import resolve_scenario
from trocar.sim.grasp import GraspOptions
from trocar.task.context import PhysicsOptions
from trocar.task.phases import StartAtHome, VisionPick
from trocar.task.physics import run_physics
from trocar.task.record import RunRecord
from trocar.task.run import true_fulcrum
from trocar.task.writer import metrics_of

#: Placement jitter of the picks: +-3 cm and +-25 deg (uniform).
JITTER_XY_M = 0.03
JITTER_YAW_DEG = 25.0
#: Range of the light scale.
LIGHT_RANGE = (0.6, 1.4)
#: What the picks are, for the result's ``pick_note``.
NOTE = (
    f"placement jitter +-{JITTER_XY_M} m, +-{JITTER_YAW_DEG} deg, light "
    f"{LIGHT_RANGE[0]}-{LIGHT_RANGE[1]}, instruments in turn"
)


def pick_scenario(base: Scenario, seed: int) -> Scenario:
    """``base`` with the seeded placement jitter, light scale and instrument of pick ``seed``."""
    rng = np.random.default_rng([seed, 10])
    light = float(rng.uniform(*LIGHT_RANGE))
    name = scene.INSTRUMENT_NAMES[seed % len(scene.INSTRUMENT_NAMES)]
    return replace(
        base,
        seed=seed,
        table=replace(base.table, jitter_xy=JITTER_XY_M, jitter_yaw_deg=JITTER_YAW_DEG),
        camera=replace(base.camera, light_scale=light),
        pick=replace(base.pick, instrument=name),
    )


def run_pick(
    seed: int, base: str = "rp3b", whole_task: bool = True, ground_truth: bool = False
) -> dict[str, Any]:
    """One seeded task picked on vision: its servo, grasp, offsets and (whole task) RCM figures.

    Args:
        seed: The pick's seed (:func:`pick_scenario`).
        base: The base scenario (a shipped name or a file).
        whole_task: Run the whole physics task; False: the start pose and the pick only.
        ground_truth: Also run the whole task on the same placement with the ground-truth pick
            (:func:`reference_task`), as the row's ``ground_truth`` (whole task only).
    """
    from trocar.sim import SceneModel

    scenario = pick_scenario(load_scenario(resolve_scenario(base)), seed)
    start = time.perf_counter()
    record = run_physics(
        scenario,
        phases=None if whole_task else (StartAtHome(), VisionPick()),
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )
    perception = dict(record.facts.get("perception", {}))
    ibvs = dict(perception.get("ibvs", {}))
    grasp = dict(record.facts.get("grasp", {}))
    offset = dict(perception.get("grasp_offset", {}))
    pick = next((p for p in record.phases if p.name == "pick"), None)
    row: dict[str, Any] = {
        "seed": seed,
        "instrument": scenario.pick.instrument,
        "light_scale": scenario.camera.light_scale,
        "status": record.status,
        "reason": "" if record.failure is None else record.failure.reason,
        "failed_phase": None if record.failure is None else record.failure.phase,
        "pick_status": None if pick is None else pick.status,
        "ibvs_converged": bool(ibvs.get("converged", False)),
        "ibvs_time_s": ibvs.get("time_s"),
        "ibvs_final_error_px": ibvs.get("final_error_px"),
        "grasp_success": bool(grasp.get("success", False)),
        "lifted_height_m": grasp.get("lifted_height_m"),
        "grasp_offset_m": offset.get("position_m"),
        "grasp_yaw_offset_rad": offset.get("yaw_rad"),
        "pregrasp_position_error_m": perception.get("pregrasp", {})
        .get("errors", {})
        .get("position_m"),
        "whole_task": whole_task,
    }
    if whole_task:
        row.update(task_figures(record))
    row["wall_s"] = time.perf_counter() - start
    if whole_task and ground_truth:
        row["ground_truth"] = reference_task(seed, base)
    return row


def task_figures(record: RunRecord) -> dict[str, Any]:
    """Whether a whole task held the instrument to the end, its RCM error and warnings.

    ``task_held``: the task succeeded, its grasp succeeded and the slip stayed at most
    :attr:`~trocar.sim.grasp.GraspOptions.max_slip_m` in every phase up to the retraction
    (``slip_max_m_to_retraction``).
    """
    grasp = dict(record.facts.get("grasp", {}))
    per_phase = dict(grasp.get("slip_max_m_per_phase", {}))
    carried = [float(v) for name, v in per_phase.items() if name not in ("place", "home")]
    slip = max(carried) if carried else None
    rcm = rcm_summary(metrics_of(record).e_rcm, np.asarray(record.log["phase"]))
    pivoting, still = rcm["pivoting"], rcm["still"]
    held = (
        record.status == "success"
        and bool(grasp.get("success", False))
        and slip is not None
        and slip <= GraspOptions().max_slip_m
    )
    return {
        "task_held": held,
        "slip_max_m_to_retraction": slip,
        "pivot_rcm_mean_m": pivoting["mean_m"],
        "pivot_rcm_max_m": pivoting["max_m"],
        "pivot_samples": pivoting["n"],
        "still_rcm_mean_m": still["mean_m"],
        "mujoco_warnings": int(record.facts.get("mujoco_warnings", 0)),
    }


def reference_task(seed: int | None = None, base: str = "rp3b") -> dict[str, Any]:
    """A whole task with the ground-truth pick: the RCM figures to compare with.

    Args:
        seed: The placement of pick ``seed`` (:func:`pick_scenario`); None: the base scenario's
            own placement.
        base: The base scenario.
    """
    from trocar.sim import SceneModel

    scenario = load_scenario(resolve_scenario(base))
    if seed is not None:
        scenario = pick_scenario(scenario, seed)
    start = time.perf_counter()
    record = run_physics(
        scenario,
        options=PhysicsOptions(perception="ground-truth"),
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )
    return {
        "seed": seed,
        "status": record.status,
        "reason": "" if record.failure is None else record.failure.reason,
        **task_figures(record),
        "wall_s": time.perf_counter() - start,
    }


def run_dynamic_vision_bench(
    *,
    seed: int = 0,
    picks: int = 20,
    processes: int = 1,
    whole_task: bool = True,
    ground_truth: bool = True,
    on_progress: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run ``picks`` seeded tasks picked on vision (seeds ``seed .. seed + picks - 1``), sum up.

    Args:
        seed: The first seed.
        picks: How many runs (>= 1).
        processes: Worker processes (1: in this process).
        whole_task: Run each whole task and the ground-truth reference task (module
            docstring); False: the start pose and the pick only, no reference.
        ground_truth: With ``whole_task``, also run each placement's whole task with the
            ground-truth pick (twice the time).
        on_progress: Told each run's row as it finishes.

    Returns:
        The keys of the module docstring.
    """
    seeds = list(range(seed, seed + picks))
    run = functools.partial(run_pick, whole_task=whole_task, ground_truth=ground_truth)
    rows: list[dict[str, Any]] = []
    if processes > 1:
        with ProcessPoolExecutor(processes) as pool:
            reference = pool.submit(reference_task) if whole_task else None
            for row in pool.map(run, seeds):
                rows.append(row)
                if on_progress is not None:
                    on_progress(row)
            truth = None if reference is None else reference.result()
    else:
        for s in seeds:
            rows.append(run(s))
            if on_progress is not None:
                on_progress(rows[-1])
        truth = reference_task() if whole_task else None
    return summarise(rows, truth, note=NOTE)


__all__ = [
    "pick_scenario",
    "reference_task",
    "run_dynamic_vision_bench",
    "run_pick",
    "summarise",
    "task_figures",
]
