"""The dynamic part of ``trocar bench vision``: seeded physics picks on vision, and their servo.

Each pick runs the start pose and the vision pick (:class:`~trocar.task.phases.VisionPick`) of the
physics task on a scenario with seeded random placements (``[table] jitter_xy`` and
``jitter_yaw_deg``), a light scale drawn uniformly from :data:`LIGHT_RANGE` and the instrument
to pick taken in turn from the four. Per pick it records the servo (converged, simulated time to
the tolerance, final pixel error), whether the grasp held and lifted the instrument, and the
grasp's offset from the grasp planned on the simulator's true pose at the same instant.

Keys (all from simulated ground truth): ``ibvs_success_rate``, ``ibvs_time_median_s``,
``ibvs_time_p95_s`` (over the converged servos), ``ibvs_final_error_max_px``,
``pick_success_rate``, ``grasp_offset_mean_m``, ``grasp_offset_max_m``,
``grasp_yaw_offset_mean_rad``, ``pick_wall_s_median`` and, per pick, ``pick_runs``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from trocar.robots import scene
from trocar.scenario import Scenario, load_scenario
from trocar.scenario.catalog import resolve_scenario
from trocar.task.phases import StartAtHome, VisionPick
from trocar.task.physics import run_physics
from trocar.task.run import true_fulcrum

#: Placement jitter of the picks: +-3 cm and +-25 deg (uniform).
JITTER_XY_M = 0.03
JITTER_YAW_DEG = 25.0
#: Range of the light scale.
LIGHT_RANGE = (0.6, 1.4)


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


def run_pick(seed: int, base: str = "rp3b") -> dict[str, Any]:
    """One seeded vision pick (start pose and pick only); its servo, grasp and offsets."""
    from trocar.sim import SceneModel

    scenario = pick_scenario(load_scenario(resolve_scenario(base)), seed)
    start = time.perf_counter()
    record = run_physics(
        scenario,
        phases=(StartAtHome(), VisionPick()),
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )
    perception = dict(record.facts.get("perception", {}))
    ibvs = dict(perception.get("ibvs", {}))
    grasp = dict(record.facts.get("grasp", {}))
    offset = dict(perception.get("grasp_offset", {}))
    return {
        "seed": seed,
        "instrument": scenario.pick.instrument,
        "light_scale": scenario.camera.light_scale,
        "status": record.status,
        "reason": "" if record.failure is None else record.failure.reason,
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
        "wall_s": time.perf_counter() - start,
    }


def run_dynamic_vision_bench(
    *,
    seed: int = 0,
    picks: int = 20,
    processes: int = 1,
    on_progress: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run ``picks`` seeded vision picks (seeds ``seed .. seed + picks - 1``) and sum them up.

    Args:
        seed: The first seed.
        picks: How many picks (>= 1).
        processes: Worker processes (1: in this process).
        on_progress: Told each pick's row as it finishes.

    Returns:
        The keys of the module docstring.
    """
    seeds = list(range(seed, seed + picks))
    rows: list[dict[str, Any]] = []
    if processes > 1:
        with ProcessPoolExecutor(processes) as pool:
            for row in pool.map(run_pick, seeds):
                rows.append(row)
                if on_progress is not None:
                    on_progress(row)
    else:
        for s in seeds:
            rows.append(run_pick(s))
            if on_progress is not None:
                on_progress(rows[-1])
    return summarise(rows)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The bench keys of a list of pick rows (:func:`run_pick`)."""
    n = len(rows)
    times = np.array([r["ibvs_time_s"] for r in rows if r["ibvs_converged"]], dtype=float)
    finals = np.array([r["ibvs_final_error_px"] for r in rows if r["ibvs_converged"]], dtype=float)
    offsets = np.array([r["grasp_offset_m"] for r in rows if r["grasp_offset_m"] is not None])
    yaws = np.array(
        [r["grasp_yaw_offset_rad"] for r in rows if r["grasp_yaw_offset_rad"] is not None]
    )
    picked = [r["grasp_success"] and r["status"] == "success" for r in rows]

    def stat(values: np.ndarray, fn: Callable[[np.ndarray], Any]) -> float | None:
        return float(fn(values)) if values.size else None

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
        "pick_note": "start pose and vision pick only (the task after the pick is not run); "
        f"placement jitter +-{JITTER_XY_M} m, +-{JITTER_YAW_DEG} deg, light "
        f"{LIGHT_RANGE[0]}-{LIGHT_RANGE[1]}, instruments in turn",
        "pick_runs": rows,
    }


__all__ = ["pick_scenario", "run_dynamic_vision_bench", "run_pick", "summarise"]
