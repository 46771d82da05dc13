"""The HTML report of a run directory: ``write_report(run_dir)`` -> ``run_dir/report.html``.

It reads ``summary.json`` and ``timeseries.parquet`` (through
:func:`~trocar.results.series.read_timeseries`) as the main job wrote them (the README, "The
run directory"), draws the figures of :mod:`trocar.results.figures` into
``run_dir/figures/`` and writes one self-contained HTML page (inline CSS, figures as relative
links). A failed or interrupted run gets a report too: it shows what exists, says what is missing
and puts the failed phase and its reason at the top. Every text taken from the files is escaped.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.results.figure_processes import write_figures_shared
from trocar.results.figures import FIGURES
from trocar.results.html_format import as_dict, as_joint_vector, as_number
from trocar.results.metrics import PAPER_TABLE_I
from trocar.results.plotting import FigureOptions
from trocar.results.report_html import FIGURE_DIR, SUMMARY, TIMESERIES, render_html
from trocar.results.report_perception import perception_section
from trocar.results.report_video import video_section
from trocar.results.series import read_timeseries
from trocar.robots import bh282, iiwa14

REPORT = "report.html"


class ReportError(TrocarError, ValueError):
    """The run directory to report on does not exist or is not a directory."""


def write_report(run_dir: Path) -> Path:
    """Write ``run_dir/report.html`` and the PNG figures it embeds (``run_dir/figures/``).

    Args:
        run_dir: A run directory written by ``trocar run`` (complete, failed or interrupted).

    Returns:
        The path of the HTML report.

    Raises:
        ReportError: If ``run_dir`` does not exist or is not a directory.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(
            f"run directory {str(run_dir)!r} does not exist or is not a directory; "
            f"write_report needs the folder written by `trocar run` ({SUMMARY}, {TIMESERIES})"
        )
    summary, notes = read_summary(run_dir / SUMMARY)
    ts, more = read_timeseries(run_dir)
    notes += more
    figures = (
        write_figures_shared(ts, run_dir / FIGURE_DIR, FIGURES, figure_options(summary))
        if ts is not None
        else []
    )
    out = run_dir / REPORT
    partial = out.with_name(REPORT + ".partial")
    sections = [
        video_section(run_dir),
        perception_section(summary, run_dir / FIGURE_DIR, FIGURE_DIR),
    ]
    partial.write_text(render_html(summary, ts, figures, notes, sections), encoding="utf-8")
    os.replace(partial, out)
    return out


def read_summary(path: Path) -> tuple[dict[str, object], list[str]]:
    """Read ``summary.json``; a missing or unreadable file gives ``{}`` and a note saying why."""
    if not path.is_file():
        return {}, [f"{path.name} is missing: the run ended before writing it."]
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        return {}, [f"{path.name} could not be read ({exc})."]
    if not isinstance(data, dict):
        return {}, [f"{path.name} holds a {type(data).__name__}, not an object."]
    return data, []


def figure_options(summary: dict[str, object]) -> FigureOptions:
    """The paper's reference values, joint limits and grasp tactile cells of ``summary.json``.

    The torque limits are ``limits.joint_torque_max`` where the summary has them, else the iiwa 14
    data-sheet limits (:data:`trocar.robots.iiwa14.TAU_MAX`, the motors' limits in the model).
    """
    paper = {**PAPER_TABLE_I, **as_dict(summary.get("paper"))}
    limits = as_dict(summary.get("limits"))
    tau_max = as_joint_vector(limits.get("joint_torque_max"))
    return FigureOptions(
        paper_pivoting_mean_m=as_number(paper["pivoting_mean_m"])
        or PAPER_TABLE_I["pivoting_mean_m"],
        paper_still_mean_m=as_number(paper.get("still_mean_m")),
        q_min=as_joint_vector(limits.get("joint_position_min")),
        q_max=as_joint_vector(limits.get("joint_position_max")),
        qd_max=as_joint_vector(limits.get("joint_speed_max")),
        qd_datasheet=as_joint_vector(limits.get("joint_speed_datasheet")),
        tau_max=np.array(iiwa14.TAU_MAX) if tau_max is None else tau_max,
        tau_max_source=(
            f"from the iiwa 14 data sheet (trocar.robots.iiwa14.TAU_MAX; {SUMMARY} lists none)"
            if tau_max is None
            else f"{SUMMARY} limits.joint_torque_max"
        ),
        tactile_n=_tactile(as_dict(summary.get("grasp")).get("tactile_n")),
    )


def _tactile(value: object) -> FloatArray | None:
    """``grasp.tactile_n`` as a float array (96,) if it is a list of 96 finite numbers."""
    numbers = [as_number(v) for v in value] if isinstance(value, list) else []
    if len(numbers) != len(bh282.TACTILE_SENSORS) or any(v is None for v in numbers):
        return None
    cells = np.array(numbers, dtype=np.float64)
    return cells if bool(np.isfinite(cells).all()) else None
