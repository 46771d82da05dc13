"""The main job: run one scenario end to end and write its run directory.

:func:`run_scenario` creates the run directory, writes the resolved ``scenario.toml`` and a first
``summary.json``, runs the mode (:func:`~trocar.task.physics.run_physics` or
:func:`~trocar.task.kinematic.run_kinematic`, each returning a frozen
:class:`~trocar.task.record.RunRecord`) and hands the record to the one writer
(:func:`~trocar.task.writer.write_run`: time series, summary, report). An error or an interrupt
leaves ``summary.json`` saying what happened and in which phase.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

import numpy as np

from trocar import __version__
from trocar.errors import TrocarError, interrupt_of
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import warm_up
from trocar.robots import scene
from trocar.scenario import Scenario
from trocar.sim import SceneModel
from trocar.task.context import PhysicsOptions
from trocar.task.progress import Progress
from trocar.task.record import RunRecord
from trocar.task.rundir import RunDirectoryError, create_run_dir, write_atomic, write_json
from trocar.task.writer import write_run

Mode = Literal["kinematic", "physics"]
#: The file of a run directory that holds the traceback of an error.
ERROR_LOG = "error.log"


class ModeError(TrocarError, ValueError):
    """The requested simulation mode is not available."""


@dataclass(frozen=True)
class RunResult:
    """A finished (or failed) run.

    Attributes:
        run_dir: The run directory.
        summary: The contents of ``summary.json``.
        record: The run's record (what the files were written from).
    """

    run_dir: Path
    summary: dict[str, Any]
    record: RunRecord

    @property
    def status(self) -> str:
        """``"success"``, ``"failed"`` or ``"aborted"``."""
        return str(self.summary["status"])


def true_fulcrum(world: SceneModel, scenario: Scenario) -> FloatArray:
    """The true trocar point [m]: the scene's ``fulcrum_<port>`` site, or a custom port's pose."""
    if scenario.port.name in scene.PORT_NAMES:
        return world.fulcrum(scenario.port.name)
    return np.asarray(scenario.port.X_WF[:3, 3], dtype=np.float64).copy()


def run_scenario(
    scenario: Scenario,
    *,
    mode: Mode = "physics",
    out: Path | str | None = None,
    root: Path | str = Path("runs"),
    physics_options: PhysicsOptions | None = None,
    progress: Progress | None = None,
) -> RunResult:
    """Run a scenario and write its run directory (``report.html`` included).

    Args:
        scenario: The validated scenario.
        mode: ``"physics"`` (the default: torque control, grasp and wall on the MuJoCo world;
            see :mod:`trocar.task.physics`) or ``"kinematic"`` (the planned trajectories played
            on the model without dynamics, the instrument fixed in the hand).
        out: Run directory (must be new or empty); default ``root/<UTC stamp>-<scenario>``.
        root: Parent directory of default run directories.
        physics_options: Settings of the physics mode (default
            :class:`~trocar.task.context.PhysicsOptions`).
        progress: Told every phase's end and, in physics, every tick
            (:mod:`trocar.task.progress`); default nothing.

    Returns:
        The :class:`RunResult`; ``summary["status"]`` is ``"failed"`` (or ``"aborted"``) with the
        phase and the reason when a phase did not succeed.

    An error or an interrupt (Ctrl-C) during the run still writes the run directory with every tick
    that ran, the phase it happened in marked ``error`` or ``interrupted`` and the rest skipped,
    and, for an error, ``error.log`` with the traceback; the exception is then raised again with
    the run directory in its ``run_dir`` attribute.

    Raises:
        ModeError: ``mode`` is not ``"kinematic"`` or ``"physics"``.
        RunDirectoryError: The run directory cannot be created or written (one message, with the
            operating system's reason).
    """
    if mode not in ("kinematic", "physics"):
        raise ModeError(f"mode {mode!r} is not available; allowed: 'kinematic', 'physics'")
    run_dir = create_run_dir(scenario.name, None if out is None else Path(out), Path(root))
    try:
        write_atomic(run_dir / "scenario.toml", scenario.to_toml().encode())
    except OSError as error:
        raise RunDirectoryError(
            f"cannot write into the run directory {str(run_dir)!r}: {error.strerror or error}; "
            "choose a writable --out"
        ) from error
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
    try:
        summary["kernel_warmup_s"] = warm_up()
        fulcrum = true_fulcrum(SceneModel(), scenario)
        if mode == "physics":
            from trocar.task.physics import run_physics

            record = run_physics(
                scenario, options=physics_options, fulcrum=fulcrum, progress=progress
            )
        else:
            from trocar.task.kinematic import run_kinematic

            record = run_kinematic(scenario, fulcrum=fulcrum, progress=progress)
        written = write_run(run_dir, record, summary)
    except BaseException as error:
        _keep(run_dir, summary, error)
        raise
    return RunResult(run_dir=run_dir, summary=written, record=record)


def _keep(run_dir: Path, summary: dict[str, Any], error: BaseException) -> None:
    """Write what a run ended by ``error`` leaves (see :func:`run_scenario`), then tag ``error``."""
    error.run_dir = run_dir  # type: ignore[attr-defined]
    interrupted = interrupt_of(error) is not None
    if not interrupted:
        text = "".join(traceback.format_exception(error))
        write_atomic(run_dir / ERROR_LOG, text.encode())
    record = getattr(error, "record", None)
    if isinstance(record, RunRecord):
        try:
            write_run(run_dir, record, summary)
            return
        except Exception as again:  # the partial record cannot be written: say so
            summary = {**summary, "writing_error": f"{type(again).__name__}: {again}"}
    status = "interrupted" if interrupted else "error"
    reason = "interrupted (Ctrl-C)" if interrupted else f"{type(error).__name__}: {error}"
    phase = getattr(error, "phase", "setup")
    write_json(
        run_dir / "summary.json",
        {**summary, "status": status, "failure": {"phase": phase, "reason": reason}},
    )


__all__ = ["ERROR_LOG", "Mode", "ModeError", "RunResult", "run_scenario", "true_fulcrum"]
