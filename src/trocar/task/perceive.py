"""The static perception task: place the instruments, look from the scan pose, estimate, compare.

:func:`perceive_scene` is what ``trocar perceive`` runs and what ``trocar bench vision`` repeats:
the world's instruments are put where the scenario says (:func:`trocar.scenario.table
.instrument_poses`, then settled by physics), the arm stands at the table scan pose
(:func:`trocar.planning.scan.table_scan`), the lights are scaled, the stereo pair is rendered and
:func:`trocar.perception.estimate_instruments` runs on the colour images and camera models alone.
The errors are measured against the simulator's settled body poses (ground truth, never the
commanded poses).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.perception import InstrumentEstimate, estimate_instruments
from trocar.planning.scan import table_scan
from trocar.scenario import Scenario
from trocar.scenario.table import instrument_poses
from trocar.sim.lighting import LightLevels, scale_lights
from trocar.sim.placement import place_instruments
from trocar.sim.render import Renderer, StereoPair
from trocar.sim.world import World


@dataclass(frozen=True)
class PoseErrors:
    """Estimate against truth: position [m], shaft axis angle [rad], roll about the shaft [rad]."""

    position_m: float
    axis_rad: float
    roll_rad: float


def pose_errors(X_est: FloatArray, X_true: FloatArray) -> PoseErrors:
    """Errors of an estimated instrument pose against the true one.

    The roll error is the angle about z_I of ``R_true^T R_est`` (its x-y block), wrapped to
    [-pi, pi]; the axis error is the angle between the two z_I axes.
    """
    position = float(np.linalg.norm(X_est[:3, 3] - X_true[:3, 3]))
    axis = float(np.arccos(np.clip(X_est[:3, 2] @ X_true[:3, 2], -1.0, 1.0)))
    R = X_true[:3, :3].T @ X_est[:3, :3]
    roll = float(np.arctan2(R[1, 0] - R[0, 1], R[0, 0] + R[1, 1]))
    return PoseErrors(position, axis, roll)


@dataclass(frozen=True, eq=False)
class SceneView:
    """One perception of the table.

    Attributes:
        pair: The rendered stereo pair (images and camera models).
        estimates: The estimate of each instrument, by name.
        truth: The simulator's pose X_WI (4, 4) [m] of each instrument, by name.
        frame_ms: Time of detection and stereo on the pair [ms] (wall clock).
        frame_cpu_ms: The same in CPU time of the process [ms] (all its threads; unlike the
            wall clock, not inflated by other processes on the machine).
    """

    pair: StereoPair
    estimates: dict[str, InstrumentEstimate]
    truth: dict[str, FloatArray]
    frame_ms: float
    frame_cpu_ms: float

    def errors(self, name: str) -> PoseErrors | None:
        """The errors of an instrument's estimate (None when it has none)."""
        estimate = self.estimates[name]
        if not estimate.success:
            return None
        return pose_errors(estimate.X_WI, self.truth[name])


class TableScene:
    """A world with its renderer at the table scan pose, for repeated placements.

    Args:
        width: Image width [px].
        height: Image height [px].
    """

    def __init__(self, width: int = 1280, height: int = 720) -> None:
        """Build the world and the renderer."""
        self.world = World()
        self.renderer = Renderer(self.world.model, width, height)
        self.levels = LightLevels.of(self.world.model)
        self.scan_q = table_scan().q

    def close(self) -> None:
        """Release the renderer and the world."""
        self.renderer.close()
        self.world.close()

    def look(self, poses: dict[str, FloatArray], light_scale: float = 1.0) -> SceneView:
        """Place the instruments at ``poses`` (settled), render from the scan pose and perceive."""
        self.world.reset(self.scan_q)
        settled = place_instruments(self.world, poses)
        scale_lights(self.world.model, light_scale, self.levels)
        data = self.world.data
        assert data is not None
        pair = self.renderer.stereo(data)
        start, cpu = time.perf_counter(), time.process_time()
        estimates = estimate_instruments(pair.left, pair.right, pair.left_camera, pair.right_camera)
        frame_ms = 1e3 * (time.perf_counter() - start)
        frame_cpu_ms = 1e3 * (time.process_time() - cpu)
        return SceneView(pair, estimates, settled, frame_ms, frame_cpu_ms)


def perceive_scenario(scenario: Scenario) -> SceneView:
    """Place the scenario's instruments, look from the scan pose and perceive (module docstring)."""
    cam = scenario.camera
    table = TableScene(cam.width, cam.height)
    try:
        return table.look(instrument_poses(scenario.table, scenario.seed), cam.light_scale)
    finally:
        table.close()


def _vector(values: FloatArray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values).ravel()]


def view_to_dict(view: SceneView) -> dict[str, Any]:
    """The JSON of ``trocar perceive``: per instrument the estimate; the truth and errors apart."""
    instruments = []
    truth: dict[str, Any] = {}
    for name, estimate in view.estimates.items():
        instruments.append(
            {
                "name": name,
                "detected": estimate.detected,
                "identified": estimate.identified,
                "reason": estimate.reason,
                "position_m": _vector(estimate.position_m),
                "quaternion_wxyz": _vector(estimate.quaternion_wxyz),
                "axis": _vector(estimate.axis),
                "residual_m": estimate.residual_m if estimate.success else None,
                "reprojection_px": estimate.reprojection_px if estimate.success else None,
            }
        )
        if name not in view.truth:
            continue
        X = view.truth[name]
        errors = view.errors(name)
        truth[name] = {
            "position_m": _vector(X[:3, 3]),
            "quaternion_wxyz": _vector(quaternion_from_matrix(X[:3, :3])),
            "axis": _vector(X[:3, 2]),
            "position_error_m": None if errors is None else errors.position_m,
            "axis_error_rad": None if errors is None else errors.axis_rad,
            "roll_error_rad": None if errors is None else errors.roll_rad,
        }
    return {
        "instruments": instruments,
        "truth": truth,
        "frame_ms": view.frame_ms,
        "frame_cpu_ms": view.frame_cpu_ms,
        "image_size_px": [view.pair.left_camera.width, view.pair.left_camera.height],
        "scan_pose_rad": _vector(table_scan().q),
    }


__all__ = [
    "PoseErrors",
    "SceneView",
    "TableScene",
    "perceive_scenario",
    "pose_errors",
    "view_to_dict",
]
