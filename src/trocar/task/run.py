"""The main job: run one scenario end to end and write its run directory.

Kinematic mode plans every phase (:func:`~trocar.planning.pivot_task.plan_pivot_task`), samples
the trajectory at 1 kHz, plays it on the MuJoCo scene with the instrument held as the scenario's
grasp says (no dynamics), and measures everything from the scene's instrument body and the true
trocar point. A failed plan still executes and logs the phases before the failure; an error or
an interrupt leaves ``summary.json`` saying what happened.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from trocar import __version__
from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk, warm_up
from trocar.planning.pivot_task import TaskLimits, TaskPlan, plan_pivot_task
from trocar.planning.trajectory import SampledTrajectory, Trajectory
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.robots import iiwa14, scene
from trocar.scenario import Scenario
from trocar.sim import GroundTruth, KinematicReplay, SceneModel
from trocar.task.metrics import (
    PAPER_TABLE_I,
    RCM_PHASES,
    SampleMetrics,
    rcm_summary,
    sample_metrics,
)
from trocar.task.rundir import create_run_dir, write_atomic, write_json, write_timeseries

if TYPE_CHECKING:
    from trocar.task.physics import PhysicsOptions

Mode = Literal["kinematic", "physics"]
#: Control and logging period [s].
PERIOD_S = 1e-3


class ModeError(TrocarError, ValueError):
    """The requested simulation mode is not available."""


@dataclass(frozen=True)
class RunResult:
    """A finished (or failed) run.

    Attributes:
        run_dir: The run directory.
        summary: The contents of ``summary.json``.
    """

    run_dir: Path
    summary: dict[str, Any]

    @property
    def status(self) -> str:
        """``"success"`` or ``"failed"``."""
        return str(self.summary["status"])


def task_limits(scenario: Scenario) -> TaskLimits:
    """The scenario's motion limits as planner limits."""
    m = scenario.motion
    return TaskLimits(
        tip_speed=m.tip_speed,
        tip_acceleration=m.tip_acceleration,
        insertion_speed=m.insertion_speed,
        joint_speed=m.joint_speed_factor * iiwa14.QD_MAX,
        joint_acceleration=np.full(iiwa14.N_JOINTS, m.joint_acceleration),
        approach_height=m.approach_height,
        dwell=m.dwell,
    )


def true_fulcrum(world: SceneModel, scenario: Scenario) -> FloatArray:
    """The true trocar point [m]: the scene's ``fulcrum_<port>`` site, or a custom port's pose."""
    if scenario.port.name in scene.PORT_NAMES:
        return world.fulcrum(scenario.port.name)
    return np.asarray(scenario.port.X_WF[:3, 3], dtype=np.float64).copy()


def measure(
    scenario: Scenario, q: FloatArray, truth: GroundTruth, fulcrum: FloatArray, tip_ref: FloatArray
) -> SampleMetrics:
    """Per-sample metrics of a run from the simulated instrument and the true trocar point."""
    return sample_metrics(
        q=q,
        tip=truth.tip,
        axis=truth.axis,
        R_WT=truth.R_WT,
        X_WF=scenario.port.X_WF,
        fulcrum=fulcrum,
        tip_ref=tip_ref,
        stiffness=scenario.wall.stiffness,
    )


def _planned_tips(
    trajectory: Trajectory, sampled: SampledTrajectory, setup: PortSetup
) -> FloatArray:
    """Planned tip in the world per sample: the tool motion where there is one, else fk of q."""
    X_WT = setup.X_WB @ fk(sampled.q) @ setup.X_ET
    tips = X_WT[:, :3, 3].copy()
    starts = trajectory.start_times
    for k, segment in enumerate(trajectory.segments):
        mask = sampled.segment == k
        planned = segment.planned_tip_F(sampled.t[mask] - starts[k]) if mask.any() else None
        if planned is not None:
            tips[mask] = planned @ setup.X_WF[:3, :3].T + setup.X_WF[:3, 3]
    return tips


def _phase_table(plan: TaskPlan, sampled: SampledTrajectory) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    starts = plan.trajectory.start_times
    segments = plan.trajectory.segments
    # Phases are laid out in order; each phase owns consecutive segments of its name.
    k = 0
    for phase in plan.phases:
        row: dict[str, Any] = {
            "name": phase.name,
            "status": phase.status,
            "planning_time_s": phase.planning_time_s,
            "duration_s": 0.0,
            "start_s": None,
            "samples": 0,
        }
        if phase.reason:
            row["reason"] = phase.reason
        first = k
        while k < len(segments) and segments[k].phase == phase.name:
            k += 1
            if phase.name == "still":
                break
        if k > first:
            row["start_s"] = float(starts[first])
            row["duration_s"] = float(sum(s.duration for s in segments[first:k]))
            row["samples"] = int(np.isin(sampled.segment, np.arange(first, k)).sum())
        rows.append(row)
    return rows


def run_scenario(
    scenario: Scenario,
    *,
    mode: Mode = "physics",
    out: Path | None = None,
    root: Path = Path("runs"),
    physics_options: PhysicsOptions | None = None,
) -> RunResult:
    """Run a scenario and write its run directory.

    Args:
        scenario: The validated scenario.
        mode: ``"physics"`` (the default: torque control, grasp and wall on the MuJoCo world;
            see :mod:`trocar.task.physics`) or ``"kinematic"`` (the planned trajectories played
            on the model without dynamics, the instrument fixed in the hand).
        out: Run directory (must be new or empty); default ``root/<UTC stamp>-<scenario>``.
        root: Parent directory of default run directories.
        physics_options: Settings of the physics mode (default
            :class:`~trocar.task.physics.PhysicsOptions`).

    Returns:
        The :class:`RunResult`; ``summary["status"]`` is ``"failed"`` with the phase and the
        reason when a phase could not be planned.

    Raises:
        ModeError: ``mode`` is not ``"kinematic"`` or ``"physics"``.
        RunDirectoryError: The run directory cannot be created.
    """
    if mode not in ("kinematic", "physics"):
        raise ModeError(f"mode {mode!r} is not available; allowed: 'kinematic', 'physics'")
    run_dir = create_run_dir(scenario.name, out, root)
    write_atomic(run_dir / "scenario.toml", scenario.to_toml().encode())
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "mode": mode,
        "status": "running",
        "failure": None,
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "trocar_version": __version__,
        "seed": scenario.seed,
    }
    write_json(run_dir / "summary.json", summary)
    stage = "planning"
    try:
        summary["kernel_warmup_s"] = warm_up()
        if mode == "physics":
            from trocar.task.physics import run_physics

            run_physics(scenario, run_dir, summary, options=physics_options)
            return RunResult(run_dir=run_dir, summary=summary)
        wall_start = time.perf_counter()
        world = SceneModel()
        setup = PortSetup(X_WF=scenario.port.X_WF, X_WB=world.X_WB, X_ET=scenario.instrument.X_ET)
        limits = task_limits(scenario)
        motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
        plan = plan_pivot_task(
            setup, motion, np.asarray(scenario.motion.start_q), limits, scenario.planner.options()
        )
        stage = "execution"
        sampled = plan.trajectory.sample(PERIOD_S)
        truth = KinematicReplay(world, setup.X_ET).replay(sampled.q)
        fulcrum = true_fulcrum(world, scenario)
        tip_ref = _planned_tips(plan.trajectory, sampled, setup)
        metrics = measure(scenario, sampled.q, truth, fulcrum, tip_ref)
        stage = "writing"
        columns = _write_timeseries(run_dir, sampled, truth, fulcrum, tip_ref, metrics)
        summary.update(
            _results(plan, sampled, metrics, limits, scenario, time.perf_counter() - wall_start)
        )
        summary["columns"] = columns
    except KeyboardInterrupt:
        stage = summary.pop("phase_in_progress", stage)
        summary.update(status="interrupted", failure={"phase": stage, "reason": "interrupted"})
        write_json(run_dir / "summary.json", summary)
        raise
    except Exception as error:
        reason = f"{type(error).__name__}: {error}"
        stage = summary.pop("phase_in_progress", stage)
        summary.update(status="error", failure={"phase": stage, "reason": reason})
        write_json(run_dir / "summary.json", summary)
        raise
    write_json(run_dir / "summary.json", summary)
    return RunResult(run_dir=run_dir, summary=summary)


def _write_timeseries(
    run_dir: Path,
    sampled: SampledTrajectory,
    truth: Any,
    fulcrum: FloatArray,
    tip_ref: FloatArray,
    metrics: Any,
    extra: Mapping[str, Any] | None = None,
) -> list[str]:
    n = sampled.t.size
    data: dict[str, Any] = {"t": sampled.t, "phase": sampled.phase}
    for j in range(7):
        data[f"q{j + 1}"] = sampled.q[:, j]
    for j in range(7):
        data[f"qd{j + 1}"] = sampled.qd[:, j]
    vectors = {
        "tip": truth.tip,
        "axis": truth.axis,
        "fulcrum": np.broadcast_to(fulcrum, (n, 3)),
        "flange": truth.flange,
        "tip_ref": tip_ref,
    }
    for name, values in vectors.items():
        for j, c in enumerate("xyz"):
            data[f"{name}_{c}"] = values[:, j]
    for name in ("tip_error", "e_rcm", "e_y", "e_z", "e_s", "wall_force", "manipulability"):
        data[name] = getattr(metrics, name)
    data.update(extra or {})
    columns = list(data)
    write_timeseries(run_dir / "timeseries.csv.gz", columns, data)
    return columns


def _results(
    plan: TaskPlan,
    sampled: SampledTrajectory,
    metrics: Any,
    limits: TaskLimits,
    scenario: Scenario,
    wall_time_s: float,
) -> dict[str, Any]:
    constrained = np.isin(sampled.phase, RCM_PHASES)
    cartesian = np.isin(sampled.phase, ("insertion", "pivot", "pivot_reverse", "retraction"))
    pivot = plan.pivot
    results: dict[str, Any] = {
        "status": "success" if plan.success else "failed",
        "failure": None if plan.success else {"phase": plan.failure_phase, "reason": plan.reason},
        "phases": _phase_table(plan, sampled),
        "duration_s": float(sampled.t[-1]) if sampled.t.size else 0.0,
        "wall_time_s": wall_time_s,
        "rcm": rcm_summary(metrics.e_rcm, sampled.phase),
        "manipulability": {
            "min": float(metrics.manipulability.min()) if sampled.t.size else None,
            "mean": float(metrics.manipulability.mean()) if sampled.t.size else None,
        },
        "tip_error_max_m": float(metrics.tip_error[cartesian].max()) if cartesian.any() else None,
        "wall_force_max_n": float(metrics.wall_force[constrained].max())
        if constrained.any()
        else None,
        "wall_stiffness_n_per_m": scenario.wall.stiffness,
        "joint_speed_max_fraction": float(np.max(np.abs(sampled.qd) / limits.joint_speed))
        if sampled.t.size
        else None,
        "limits": {
            "joint_position_min": iiwa14.Q_MIN,
            "joint_position_max": iiwa14.Q_MAX,
            "joint_speed_max": limits.joint_speed,
            "joint_speed_datasheet": iiwa14.QD_MAX,
            "joint_acceleration_max": limits.joint_acceleration,
        },
        "paper": PAPER_TABLE_I,
    }
    if pivot is not None and pivot.path is not None:
        results["planner"] = {
            "gc": pivot.path.gc,
            "psi_mode": scenario.planner.psi_mode,
            "objective": pivot.objective,
            "rcm_check_max_m": pivot.rcm_check_max_m,
            "samples": int(pivot.path.s.size),
            "psi_range_rad": [float(pivot.path.psi.min()), float(pivot.path.psi.max())],
            "planning_time_s": pivot.planning_time_s,
        }
    return results
