"""What a worker does for one run of a study: :func:`execute` a :class:`RunSpec`, return its row.

- ``run``: :func:`trocar.task.run_scenario` (option ``mode``, ``physics`` by default; option
  ``grasp_jitter_m``, the seeded grasp offset of
  :class:`~trocar.task.context.PhysicsOptions`, 0 by default, which needs option ``perception =
  "ground-truth"``; the default pick is ``vision``) into
  ``runs/<run_id>/``; the row is the summary flattened
  (:func:`~trocar.experiments.rows.summary_row`) plus the paper's one-component metric
  recomputed from the run's time series (``paper_metric.pivoting.mean_m``, ...).
- ``dry_run``: :func:`trocar.task.dry_run.dry_run` with the free-space planner of option
  ``planner``; its result goes to ``runs/<run_id>/dry_run.json``, its rows to ``plan.*``.
- ``port``: :func:`~trocar.experiments.reach.reach_from_port` for the port of option ``port``
  (``[x, y, z, rotation about world x]``) and the targets of the scenario's path (or option
  ``box`` ``[x0, y0, z0, x1, y1, z1]``), with the robot base at option ``base`` ``[x, y, z]``
  (the scene's base by default); the row has ``port_*``, ``base_x``, ``base_y``, ``base_z`` and
  the reach.

Every row has ``run_id``, ``job``, ``seed``, ``param.<key>`` for each scenario override,
``status``, ``error`` (None, or the exception's type and message: a run that raises is a row
with status ``error``, never an exception), ``worker`` (the Dask worker's address, or
``local``) and ``run_wall_s``.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from trocar.experiments.paper_metric import paper_metric_of
from trocar.experiments.reach import (
    base_pose,
    box_targets,
    path_targets,
    port_pose,
    reach_from_port,
)
from trocar.experiments.rows import flatten, summary_row
from trocar.experiments.spec import RunSpec, StudyError
from trocar.results.series import read_timeseries
from trocar.robots import scene
from trocar.scenario import Scenario, load_scenario, parse_scenario, resolve_scenario


def build_scenario(spec: RunSpec) -> Scenario:
    """The run's scenario: ``spec.scenario`` with its seed and overrides.

    Raises:
        ScenarioError: An override names an unknown key or gives a bad value (the message
            names the key and what is allowed).
    """
    base = load_scenario(resolve_scenario(spec.scenario))
    data: dict[str, Any] = base.to_dict()
    data["seed"] = spec.seed
    for key, value in spec.overrides.items():
        set_key(data, key, value)
    return parse_scenario(data, name=base.name)


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` (``wall.stiffness``) in nested tables, creating missing tables."""
    *tables, last = key.split(".")
    node = data
    for name in tables:
        child = node.setdefault(name, {})
        if not isinstance(child, dict):
            raise StudyError(f"scenario key {key!r}: {name!r} is a value, not a table")
        node = child
    node[last] = value


def worker_name() -> str:
    """The address of the Dask worker running this, or ``local`` outside a worker."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def execute(spec: RunSpec, runs_dir: str) -> dict[str, Any]:
    """Run ``spec`` (see the module docstring) and return its row; never raises for the run."""
    start = time.perf_counter()
    row: dict[str, Any] = {"run_id": spec.run_id, "job": spec.job, "seed": spec.seed}
    row.update({f"param.{k}": _cell(v) for k, v in spec.overrides.items()})
    row.update({f"option.{k}": _cell(v) for k, v in spec.options.items()})
    row.update(status="error", error=None)
    try:
        out = Path(runs_dir) / spec.run_id
        if spec.job == "run":
            row.update(_run(spec, out))
        elif spec.job == "dry_run":
            row.update(_dry_run(spec, out))
        else:
            row.update(_port(spec))
    except Exception as error:
        row.update(status="error", error=f"{type(error).__name__}: {error}")
    row["worker"] = worker_name()
    row["run_wall_s"] = time.perf_counter() - start
    return row


def _cell(value: Any) -> Any:
    """A parameter as one Parquet cell (lists as their JSON text)."""
    return json.dumps(value) if isinstance(value, (list, tuple, dict)) else value


def _fresh(out: Path) -> Path:
    """An empty run directory (what an interrupted earlier try left there is removed)."""
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    return out


def _run(spec: RunSpec, out: Path) -> dict[str, Any]:
    """The ``run`` job."""
    from trocar.task import run_scenario
    from trocar.task.context import PhysicsOptions

    scenario = build_scenario(spec)
    mode = spec.options.get("mode", "physics")
    perception = spec.options.get("perception", "vision")
    if perception not in ("vision", "ground-truth"):
        raise StudyError(f"option perception must be vision or ground-truth, got {perception!r}")
    options = PhysicsOptions(
        grasp_jitter_m=float(spec.options.get("grasp_jitter_m", 0.0)), perception=perception
    )
    result = run_scenario(scenario, mode=mode, out=_fresh(out), physics_options=options)
    return run_row(result.summary, result.run_dir)


def run_row(summary: Mapping[str, Any], run_dir: Path) -> dict[str, Any]:
    """The row of a run directory: its summary flattened and the paper's metric of its series."""
    row = summary_row(summary)
    ts, _ = read_timeseries(run_dir)
    if ts is not None and ts.has("tip_x", "axis_x", "fulcrum_x"):
        row.update(flatten({"paper_metric": paper_metric_of(ts)}))
    return row


def _dry_run(spec: RunSpec, out: Path) -> dict[str, Any]:
    """The ``dry_run`` job."""
    from trocar.planning.freespace import FreeSpaceOptions
    from trocar.task.dry_run import dry_run
    from trocar.task.rundir import write_json

    scenario = build_scenario(spec)
    result = dry_run(scenario, free_space=FreeSpaceOptions(planner=spec.options["planner"]))
    data = result.to_dict()
    write_json(_fresh(out) / "dry_run.json", data)
    row = summary_row({k: v for k, v in data.items() if k != "facts"})
    row["status"] = "success" if result.success else "failed"
    return row


def _port(spec: RunSpec) -> dict[str, Any]:
    """The ``port`` job."""
    scenario = build_scenario(spec)
    port = np.asarray(spec.options["port"], dtype=np.float64)
    box = spec.options.get("box")
    targets = (
        path_targets(scenario)
        if box is None
        else box_targets(np.asarray(box[:3], dtype=float), np.asarray(box[3:], dtype=float))
    )
    base = spec.options.get("base")
    X_WB = scene.X_WB if base is None else base_pose(np.asarray(base, dtype=np.float64))
    reach: Mapping[str, Any] = reach_from_port(
        port_pose(port),
        targets,
        scenario.instrument.X_ET,
        scenario.instrument.max_insertion,
        X_WB,
    )
    return {
        "status": "success",
        **{f"port_{c}": float(v) for c, v in zip(("x", "y", "z", "rotation_x"), port, strict=True)},
        **{f"base_{c}": float(v) for c, v in zip("xyz", X_WB[:3, 3], strict=True)},
        **reach,
    }


__all__ = ["build_scenario", "execute", "run_row", "set_key", "worker_name"]
