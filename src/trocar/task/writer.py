"""The one writer of a run directory: a :class:`~trocar.task.record.RunRecord` to its files.

:func:`write_run` computes the per-sample metrics from the record's log (the simulated instrument
and the true trocar point, :func:`~trocar.results.metrics.sample_metrics`), writes
``timeseries.parquet`` (the log's columns, see :func:`timeseries_columns`, then the true trocar
point of every tick, which moves with the patient under a fault, and the metrics; the fields of
:data:`EXACT_FIELDS` as float64, the rest as float32, the columns logged at a lower rate with
nulls on the rows between), ``summary.json`` (the summary so far, the
phase table, the statistics, and the facts of the phases and of the mode) and ``report.html``
with its figures.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from trocar.results.metrics import (
    PAPER_TABLE_I,
    RCM_PHASES,
    SampleMetrics,
    rcm_summary,
    sample_metrics,
)
from trocar.results.report import write_report
from trocar.results.report_html import FIGURE_DIR
from trocar.results.report_perception import write_images
from trocar.results.series import TIMESERIES
from trocar.robots import iiwa14
from trocar.sim.loop import LOG_EVERY, LOGGED
from trocar.sim.sample import column_names
from trocar.task.plans import task_limits
from trocar.task.record import RunRecord
from trocar.task.rundir import write_json, write_timeseries

#: Metric columns, in order (``wall_force`` from the metrics only where the log has none).
METRIC_COLUMNS = ("tip_error", "e_rcm", "e_y", "e_z", "e_s", "wall_force", "manipulability")
#: Phases whose tip follows a Cartesian plan (the tip error is reported over these).
CARTESIAN = ("insertion", "pivot", "pivot_reverse", "retraction")
#: Fields whose columns keep float64 (bit-identical to the log): where float32 rounding (a
#: relative 6e-8) would be of the size of what the run measures, or where the paper's table is
#: read bit for bit:
#:
#: - ``t``: the tick times exactly (float32 would step by 4 us after 32 s); 0.3 % of the file;
#: - ``tip``, ``fulcrum``: points about 1 m from the origin, which float32 rounds by 30-60 nm,
#:   more than the RCM error itself (0.009 um while pivoting; the RCM error recomputed from a
#:   float32 tip is off by 15 nm on average, 41 nm at most, on rp3b);
#: - ``axis``: a unit vector that float32 rounds by up to 6e-8 rad, which moves the shaft line
#:   at the trocar point by up to 3.7 nm (40 % of the RCM error) on rp3b: with the three in
#:   float64 the RCM error and the paper's one-component metric are recomputed from the file
#:   exactly (``e_rcm`` to 0 m);
#: - ``e_rcm``: Table I's metric, so that the summary's statistics are the file's bit for bit.
#:
#: Every other column is float32, a relative 6e-8 of its value: the joint state (``q`` to 1e-7
#: rad; the tip is not the flange's forward kinematics, the instrument is held by contacts, so
#: the RCM geometry is logged itself), the speeds, torques and forces, the error components
#: ``e_y``, ``e_z``, ``e_s`` (values of 1e-7 m rounded by 1e-14 m), the wall force and the slip
#: (mN and um rounded by 1e-10 of their scale), and the replay state (finger joints, instrument
#: poses to 1e-7 m and 1e-7 rad: a replay is exact to well under the width of a pixel).
EXACT_FIELDS = frozenset({"t", "tip", "axis", "fulcrum", "e_rcm"})


def is_exact(column: str) -> bool:
    """Whether a time-series column is stored as float64 (its field, or itself, is exact)."""
    return column in EXACT_FIELDS or field_of(column) in EXACT_FIELDS


def field_of(column: str) -> str:
    """The logged field of a time-series column (``q3`` -> ``q``, ``tip_x`` -> ``tip``)."""
    return re.sub(r"(_[xyz]|\d+)$", "", column)


def fulcrum_per_tick(record: RunRecord) -> np.ndarray:
    """The true trocar point of every tick (n, 3) [m]: the record's, moved with the patient."""
    log = record.log
    fulcrum = np.broadcast_to(np.asarray(record.fulcrum, dtype=np.float64), (log.n, 3))
    if "patient_offset" in log.arrays and log.n:
        return np.asarray(fulcrum + np.asarray(log["patient_offset"], dtype=np.float64))
    return np.array(fulcrum)


def metrics_of(record: RunRecord) -> SampleMetrics:
    """Per-sample metrics of the record's log (the wall force the world applied, in physics)."""
    log, scenario = record.log, record.scenario
    m = sample_metrics(
        q=np.asarray(log["q"], dtype=np.float64),
        tip=np.asarray(log["tip"], dtype=np.float64),
        axis=np.asarray(log["axis"], dtype=np.float64),
        R_WT=np.asarray(log["R_WT"], dtype=np.float64),
        X_WF=scenario.port.X_WF,
        fulcrum=fulcrum_per_tick(record),
        tip_ref=np.asarray(log["tip_ref"], dtype=np.float64),
        stiffness=scenario.wall.stiffness,
    )
    if "wall_force" in log.arrays:
        return replace(m, wall_force=np.asarray(log["wall_force"], dtype=np.float64))
    return m


def timeseries_columns(record: RunRecord, metrics: SampleMetrics) -> dict[str, np.ndarray]:
    """Every time-series column of the record, in order (see the module docstring)."""
    log = record.log
    data: dict[str, np.ndarray] = {"t": np.asarray(log["t"]), "phase": np.asarray(log["phase"])}
    for name in LOGGED:
        if name in data or name not in log.arrays:
            continue
        values = np.asarray(log[name])
        if values.dtype == np.bool_:
            values = values.astype(np.float64)
        flat = values.reshape(values.shape[0], int(np.prod(values.shape[1:])))
        if name in LOG_EVERY:  # a column at a lower rate: NaN between its rows
            flat = np.where(np.arange(log.n)[:, None] % LOG_EVERY[name] == 0, flat, np.nan)
        for j, column in enumerate(column_names(name, values)):
            data[column] = flat[:, j]
    fulcrum = fulcrum_per_tick(record)
    for j, c in enumerate("xyz"):
        data[f"fulcrum_{c}"] = fulcrum[:, j]
    for name in METRIC_COLUMNS:
        data.setdefault(name, np.asarray(getattr(metrics, name)))
    return data


def summary_of(record: RunRecord, metrics: SampleMetrics) -> dict[str, Any]:
    """The results part of ``summary.json`` (see the README for every key)."""
    log, scenario = record.log, record.scenario
    phase = np.asarray(log["phase"])
    constrained = np.isin(phase, RCM_PHASES)
    cartesian = np.isin(phase, CARTESIAN)
    limits = task_limits(scenario)
    qd = np.asarray(log["qd"], dtype=np.float64)
    results: dict[str, Any] = {
        "status": record.status,
        "failure": None if record.failure is None else record.failure.as_dict(),
        "phases": [row for outcome in record.phases for row in outcome.rows()],
        "duration_s": float(log["t"][-1]) if log.n else 0.0,
        "wall_time_s": record.wall_time_s,
        "rcm": rcm_summary(metrics.e_rcm, phase),
        "manipulability": {
            "min": float(metrics.manipulability.min()) if log.n else None,
            "mean": float(metrics.manipulability.mean()) if log.n else None,
        },
        "tip_error_max_m": float(metrics.tip_error[cartesian].max()) if cartesian.any() else None,
        "wall_force_max_n": float(metrics.wall_force[constrained].max())
        if constrained.any()
        else None,
        "wall_stiffness_n_per_m": scenario.wall.stiffness,
        "joint_speed_max_fraction": float(np.max(np.abs(qd) / limits.joint_speed))
        if log.n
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
    results.update(record.facts)
    return results


def write_run(run_dir: Path, record: RunRecord, summary: dict[str, Any]) -> dict[str, Any]:
    """Write the record's time series, summary and report into ``run_dir``.

    Args:
        run_dir: The run directory (``scenario.toml`` and a first ``summary.json`` in it).
        record: The finished run.
        summary: What the summary holds so far (scenario, mode, seed, version, ...); not changed.

    Returns:
        The summary as written.
    """
    metrics = metrics_of(record)
    data = timeseries_columns(record, metrics)
    exact = [name for name in data if is_exact(name)]
    sparse = [name for name in data if field_of(name) in LOG_EVERY]
    write_timeseries(run_dir / TIMESERIES, data, exact=exact, sparse=sparse)
    written = {**summary, **summary_of(record, metrics), "columns": list(data)}
    write_json(run_dir / "summary.json", written)
    write_images(dict(record.images), run_dir / FIGURE_DIR)
    write_report(run_dir)
    return written


__all__ = [
    "EXACT_FIELDS",
    "METRIC_COLUMNS",
    "field_of",
    "fulcrum_per_tick",
    "is_exact",
    "metrics_of",
    "summary_of",
    "timeseries_columns",
    "write_run",
]
