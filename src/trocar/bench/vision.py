"""``trocar bench vision``: how well and how fast the hand's stereo pair sees the table and ports.

Static part (this module, :func:`run_static_vision_bench`): ``placements`` seeded random scenes.
Scene k draws, from ``seed + k``, every instrument's offset within +-:data:`JITTER_XY` in x and y
and +-:data:`JITTER_YAW_DEG` in yaw from the scene's layout (redrawn while any two meet or one
leaves the table, :func:`trocar.scenario.table.instrument_poses`) and a light scale in
[:data:`LIGHT_MIN`, :data:`LIGHT_MAX`]. The instruments settle on the table under physics; the
arm stands at the table scan pose; detection, identification and stereo run on the rendered
colour images and camera models. Errors are against the simulator's settled body poses; rates
count instrument sightings (placements x 4).

Ports: the phantom scan pose's stereo pair at :data:`PORT_LIGHTS` light scales, each port's
estimated centre and axis against its ``fulcrum_Fk`` site.

Dynamic part (servoing, vision picks): :func:`run_vision_benchmark` merges the keys that
``trocar.bench.vision_dynamic.run_dynamic_vision_bench(seed=..., picks=...)`` returns when that
module is installed and ``dynamic`` is asked for; it extends the static result and never
overwrites a static key.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from trocar.perception.ports import estimate_ports
from trocar.planning.scan import phantom_scan
from trocar.robots import scene
from trocar.scenario.table import TableSpec, instrument_poses
from trocar.sim.lighting import LightLevels, scale_lights
from trocar.sim.render import Renderer
from trocar.sim.scene import SceneModel
from trocar.task.perceive import TableScene

#: Placement jitter [m], [deg] and light scale range of the static benchmark (the issue's).
JITTER_XY = 0.03
JITTER_YAW_DEG = 25.0
LIGHT_MIN, LIGHT_MAX = 0.6, 1.4
#: Sightings with the largest position errors listed in the result.
WORST = 5
#: Light scales of the port views.
PORT_LIGHTS = (0.6, 0.8, 1.0, 1.2, 1.4)


def _stats(values: list[float], prefix: str, unit: str) -> dict[str, float | None]:
    if not values:
        return {f"{prefix}_mean_{unit}": None, f"{prefix}_max_{unit}": None}
    return {
        f"{prefix}_mean_{unit}": float(np.mean(values)),
        f"{prefix}_max_{unit}": float(np.max(values)),
    }


def port_errors(width: int, height: int) -> dict[str, Any]:
    """Port centre and axis errors of the phantom scan view at each of :data:`PORT_LIGHTS`."""
    model = SceneModel()
    model.data.qpos[model.arm_qpos] = phantom_scan().q
    model.forward()
    levels = LightLevels.of(model.model)
    positions: list[float] = []
    axes: list[float] = []
    found = 0
    with Renderer(model.model, width, height) as renderer:
        for light in PORT_LIGHTS:
            scale_lights(model.model, light, levels)
            pair = renderer.stereo(model.data)
            estimates = estimate_ports(pair.left, pair.right, pair.left_camera, pair.right_camera)
            for estimate in estimates:
                if estimate.name not in scene.PORT_NAMES:
                    continue
                found += 1
                X = model.fulcrum_pose(estimate.name)
                positions.append(float(np.linalg.norm(estimate.centre_m - X[:3, 3])))
                axes.append(float(np.arccos(np.clip(estimate.axis @ X[:3, 2], -1.0, 1.0))))
    return {
        "port_detection_rate": found / (len(PORT_LIGHTS) * len(scene.PORT_NAMES)),
        **_stats(positions, "port_position_error", "m"),
        "port_axis_error_mean_rad": float(np.mean(axes)) if axes else None,
        "port_axis_error_max_rad": float(np.max(axes)) if axes else None,
    }


def run_static_vision_bench(
    *,
    placements: int = 200,
    seed: int = 0,
    width: int = 1280,
    height: int = 720,
    on_placement: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """The static benchmark (module docstring): rates, errors, frame time and the ports.

    Args:
        placements: Seeded random placements (each of all four instruments).
        seed: First seed (placement k uses ``seed + k``).
        width: Image width [px].
        height: Image height [px].
        on_placement: Called with the number of placements done after each.

    Returns:
        ``detection_rate``, ``identification_rate``, ``position_error_mean_m`` / ``_max_m``,
        ``axis_error_mean_rad`` / ``_max_rad``, ``roll_error_mean_rad`` (of its magnitude),
        ``frame_ms_median`` (detection and stereo of one stereo pair, wall clock) and
        ``frame_cpu_ms_median`` (the same in the process's CPU time), ``opencv_threads`` (the
        threads OpenCV may use, ``cv2.getNumThreads()``), the port keys of
        :func:`port_errors`, the sightings that failed, the :data:`WORST` with the largest
        position errors, and the settings.
    """
    table_spec = TableSpec(jitter_xy=JITTER_XY, jitter_yaw_deg=JITTER_YAW_DEG)
    table = TableScene(width, height)
    sightings = detected = identified = 0
    positions: list[float] = []
    axes: list[float] = []
    rolls: list[float] = []
    frames: list[float] = []
    cpu_frames: list[float] = []
    failures: list[dict[str, Any]] = []
    sightings_of: list[dict[str, Any]] = []
    start = time.perf_counter()
    try:
        for k in range(placements):
            light = float(np.random.default_rng([seed + k, 1]).uniform(LIGHT_MIN, LIGHT_MAX))
            view = table.look(instrument_poses(table_spec, seed + k), light)
            frames.append(view.frame_ms)
            cpu_frames.append(view.frame_cpu_ms)
            for name in scene.INSTRUMENT_NAMES:
                sightings += 1
                estimate = view.estimates[name]
                detected += int(estimate.detected)
                identified += int(estimate.identified)
                errors = view.errors(name)
                if errors is None:
                    failures.append(
                        {"seed": seed + k, "instrument": name, "reason": estimate.reason}
                    )
                    continue
                sightings_of.append(
                    {
                        "seed": seed + k,
                        "instrument": name,
                        "light_scale": light,
                        "position_error_m": errors.position_m,
                        "axis_error_rad": errors.axis_rad,
                    }
                )
                positions.append(errors.position_m)
                axes.append(errors.axis_rad)
                rolls.append(abs(errors.roll_rad))
            if on_placement is not None:
                on_placement(k + 1)
    finally:
        table.close()
    return {
        "placements": placements,
        "seed": seed,
        "image_size_px": [width, height],
        "jitter_xy_m": JITTER_XY,
        "jitter_yaw_deg": JITTER_YAW_DEG,
        "light_scale_range": [LIGHT_MIN, LIGHT_MAX],
        "detection_rate": detected / sightings,
        "identification_rate": identified / sightings,
        **_stats(positions, "position_error", "m"),
        **_stats(axes, "axis_error", "rad"),
        "roll_error_mean_rad": float(np.mean(rolls)) if rolls else None,
        "frame_ms_median": float(np.median(frames)),
        "frame_cpu_ms_median": float(np.median(cpu_frames)),
        "opencv_threads": cv2.getNumThreads(),
        **port_errors(width, height),
        "failures": failures,
        "worst": sorted(sightings_of, key=lambda row: -row["position_error_m"])[:WORST],
        "wall_time_s": time.perf_counter() - start,
    }


def run_vision_benchmark(
    *,
    placements: int = 200,
    seed: int = 0,
    width: int = 1280,
    height: int = 720,
    picks: int = 20,
    dynamic: bool = True,
    on_placement: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """The whole vision benchmark: the static part, then the dynamic part's keys if available.

    Args:
        placements: Static placements (see :func:`run_static_vision_bench`).
        seed: Seed of both parts.
        width: Image width [px].
        height: Image height [px].
        picks: Physics picks on vision of the dynamic part.
        dynamic: Run the dynamic part (``trocar.bench.vision_dynamic``) when it is installed.
        on_placement: Progress callback of the static part.

    Returns:
        The static keys, then the dynamic part's keys (a static key is never overwritten);
        ``dynamic`` says whether the dynamic part ran.
    """
    result = run_static_vision_bench(
        placements=placements, seed=seed, width=width, height=height, on_placement=on_placement
    )
    ran = False
    if dynamic and importlib.util.find_spec("trocar.bench.vision_dynamic") is not None:
        from trocar.bench import vision_dynamic  # type: ignore[attr-defined, unused-ignore]

        extra = vision_dynamic.run_dynamic_vision_bench(seed=seed, picks=picks)
        result.update({k: v for k, v in extra.items() if k not in result})
        ran = True
    result["dynamic"] = ran
    return result


__all__ = ["port_errors", "run_static_vision_bench", "run_vision_benchmark"]
