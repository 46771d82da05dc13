"""The tables of a run report that every mode has: phases, RCM error, metrics, planner, limits.

Each reads ``summary.json`` (the time series where the summary lacks what it needs) and says
where its numbers come from. The RCM error is tabled only for the phases with the tip in the
port (:data:`~trocar.results.metrics.RCM_PHASES`): before the insertion and after the retraction
the distance from the trocar point to the shaft line is no RCM error (it reaches metres).
"""

from __future__ import annotations

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.results.figures import MEASURED
from trocar.results.html_format import (
    as_dict,
    as_joint_vector,
    as_number,
    force,
    length,
    quantity_table,
    sig3,
    status,
    table,
    text,
)
from trocar.results.metrics import PAPER, PAPER_TABLE_I, PIVOTING, RCM_PHASES
from trocar.results.series import TIMESERIES, TimeSeries

SUMMARY = "summary.json"
IN_PORT = ", ".join(RCM_PHASES)
"""The phases with the tip in the port, as the report names them."""
_LIMIT_KEYS = (
    "joint_position_min",
    "joint_position_max",
    "joint_speed_max",
    "joint_speed_datasheet",
)
_LIMIT_HEADERS = ("q min [rad]", "q max [rad]", "speed limit [rad/s]", "data sheet [rad/s]")


def phases_table(summary: dict[str, object], ts: TimeSeries | None) -> str:
    """The phases in order: status, planning time, start, duration, samples and reason."""
    phases = summary.get("phases")
    rows: list[list[str]] = []
    for entry in map(as_dict, phases if isinstance(phases, list) else []):
        planning, start, duration = (
            as_number(entry.get(k)) for k in ("planning_time_s", "start_s", "duration_s")
        )
        rows.append(
            [
                text(entry.get("name", "?")),
                status(entry.get("status")),
                sig3(planning, 1e-3),
                text(None if start is None else f"{start:.3f}"),
                text(None if duration is None else f"{duration:.3f}"),
                text(entry.get("samples")),
                text(entry.get("reason", "")),
            ]
        )
    source = f"from {SUMMARY}"
    if not rows and ts is not None:
        source = f"from the phase column of {TIMESERIES} ({SUMMARY} lists none)"
        for span in ts.spans():
            begin, span_s = f"{span.start_s:.3f}", f"{span.end_s - span.start_s:.3f}"
            samples = str(span.rows.stop - span.rows.start)
            rows.append([text(span.name), status(None), text(None), begin, span_s, samples, ""])
    headers = ["phase", "status", "planning [ms]", "start [s]", "duration [s]", "samples"]
    if any(row[-1] for row in rows):
        headers.append("reason")
    else:
        rows = [row[:-1] for row in rows]
    return f"<h2>Phases</h2><p>Phases {source}.</p>\n" + table(headers, rows)


def _stats(values: FloatArray) -> dict[str, object]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"n": 0}
    return {"mean_m": v.mean(), "std_m": v.std(), "max_m": v.max(), "n": v.size}


def _stats_from(ts: TimeSeries) -> dict[str, object]:
    """RCM statistics like the summary's, from the time series (when the summary has none)."""
    e = ts["e_rcm"]
    return {
        "pivoting": _stats(e[ts.in_phases(PIVOTING)]),
        "still": _stats(e[ts.in_phases(("still",))]),
        "all": _stats(e[ts.in_phases(RCM_PHASES)]),
        "per_phase": {p: _stats(e[ts.phase == p]) for p in RCM_PHASES if p in ts.phase},
    }


def rcm_table(summary: dict[str, object], ts: TimeSeries | None) -> str:
    """RCM error statistics over the phases with the tip in the port, and the paper's Table I."""
    rcm, source = as_dict(summary.get("rcm")), f"from {SUMMARY}"
    if not rcm and ts is not None and ts.has("e_rcm"):
        rcm, source = _stats_from(ts), f"computed from {TIMESERIES} ({SUMMARY} has none)"
    if not rcm:
        return "<h2>RCM error</h2><p class=missing>No RCM statistics recorded.</p>\n"
    paper = {**PAPER_TABLE_I, **as_dict(summary.get("paper"))}
    per_phase = as_dict(rcm.get("per_phase"))
    sets = [
        ("pivoting (pivot + pivot_reverse)", rcm.get("pivoting"), "pivoting"),
        ("inserted and still", rcm.get("still"), "still"),
        (f"all phases with the tip in the port ({IN_PORT})", rcm.get("all"), ""),
    ]
    sets += [(f"phase {k}", per_phase[k], "") for k in RCM_PHASES if k in per_phase]
    rows = []
    for label, stats, key in sets:
        s = as_dict(stats)
        ours = [sig3(as_number(s.get(k)), 1e-6) for k in ("mean_m", "std_m", "max_m")]
        theirs = [sig3(as_number(paper.get(f"{key}_{k}")), 1e-6) for k in ("mean_m", "std_m")]
        rows.append([text(label), *ours, text(s.get("n")), *theirs, text(paper.get(f"{key}_n"))])
    headers = ["set", "mean [µm]", "std [µm]", "max [µm]", "n"]
    headers += ["paper mean [µm]", "paper std [µm]", "paper n"]
    return (
        f"<h2>RCM error</h2><p>Statistics of e_rcm {source} over the phases with the tip in the "
        f"port ({IN_PORT}), {MEASURED}. Before the insertion and after the retraction the "
        "tip is outside the port, where the distance from the trocar point to the shaft line "
        "is no RCM error, so those phases have no row. A phase that runs twice (the two still "
        "dwells) has one row over both. The paper's values are its Table I "
        f"({text(PAPER)}, Section IV; 10 runs), measured from commanded values as a distance to "
        "a plane that sees one component of the error (see the README, &ldquo;Where the numbers "
        "come from&rdquo;): they are optimistic and not comparable one to one.</p>\n"
        + table(headers, rows)
    )


def simulated_time(summary: dict[str, object], ts: TimeSeries | None) -> tuple[str, str] | None:
    """The one simulated time of the run: (label with its definition, value in s), or None.

    It is the number of logged ticks times the control period (``simulated_time_s`` of a physics
    summary), else the time of the last logged tick (``duration_s``), else the span of the time
    series; the ticks run from the first move of the first phase that logged any to the end.
    """
    value = as_number(summary.get("simulated_time_s"))
    value = as_number(summary.get("duration_s")) if value is None else value
    if value is None and ts is not None and len(ts) > 1:
        value = float(ts.t[-1] - ts.t[0]) + float(np.median(np.diff(ts.t)))
    if value is None:
        return None
    phases = summary.get("phases")
    logged = [
        entry.get("name")
        for entry in map(as_dict, phases if isinstance(phases, list) else [])
        if (as_number(entry.get("samples")) or 0) > 0
    ]
    first = logged[0] if logged else (str(ts.phase[0]) if ts is not None and len(ts) else None)
    where = f", from the first move of the {first} to the end of the run" if first else ""
    return f"simulated time (of the logged ticks{where})", f"{value:.2f} s"


def metrics_table(summary: dict[str, object], ts: TimeSeries | None) -> str:
    """Manipulability, tip error, wall force, speeds, the simulated time and the wall time."""
    manip = as_dict(summary.get("manipulability"))

    def number(key: str, unit: str = "", source: dict[str, object] = summary) -> str | None:
        value = as_number(source.get(key))
        return None if value is None else f"{sig3(value)} {unit}".rstrip()

    tip, wall = (
        as_number(summary.get("tip_error_max_m")),
        as_number(summary.get("wall_force_max_n")),
    )
    rows: list[tuple[str, str | None]] = [
        ("manipulability min", number("min", source=manip)),
        ("manipulability mean", number("mean", source=manip)),
        (
            "tip tracking error max (insertion, pivots, retraction)",
            None if tip is None else length(tip),
        ),
        (f"wall force max ({IN_PORT})", None if wall is None else force(wall)),
        ("wall stiffness lambda", number("wall_stiffness_n_per_m", "N/m")),
        ("largest joint speed / the scenario's speed limit", number("joint_speed_max_fraction")),
    ]
    rows.append(simulated_time(summary, ts) or ("simulated time", None))
    rows.append(("wall-clock time of the run", number("wall_time_s", "s")))
    return quantity_table("Other metrics", f"From {SUMMARY}, measured in the simulation.", rows)


def _planner_value(key: str, value: object) -> str:
    if key == "gc" and isinstance(value, list):
        return text(", ".join(f"{v:+.0f}" if as_number(v) is not None else str(v) for v in value))
    if key == "psi_range_rad" and isinstance(value, list) and len(value) == 2:
        lo, hi = (as_number(v) for v in value)
        return f"{sig3(lo)} to {sig3(hi)} rad"
    number = as_number(value)
    if number is None:
        return text(value)
    if key.endswith("_m"):
        return length(number)
    if key.endswith("_s"):
        return f"{sig3(number, 1e-3)} ms"
    return f"{number:.0f}" if key == "samples" else sig3(number)


_PLANNER_LABELS = {
    "gc": "global configuration (signs of q2, q4, q6)",
    "psi_mode": "arm-angle mode",
    "objective": "objective J (mean dexterity minus the arm-angle travel penalty)",
    "rcm_check_max_m": "largest RCM error of the planned trajectory (on a 10x finer grid)",
    "samples": "samples of the planned joint path",
    "psi_range_rad": "arm angle psi along the pivot",
    "planning_time_s": "planning time",
}


def planner_table(summary: dict[str, object]) -> str:
    """The pivot planner's configuration and objective (``planner``), with readable names."""
    planner = as_dict(summary.get("planner"))
    rows = [(_PLANNER_LABELS.get(k, k), _planner_value(k, v)) for k, v in planner.items()]
    return quantity_table("Pivot planner", f"The plan of the pivot, from {SUMMARY}.", rows)


def limits_table(summary: dict[str, object]) -> str:
    """The joint position and speed limits the run planned with."""
    limits = as_dict(summary.get("limits"))
    vectors = [as_joint_vector(limits.get(key)) for key in _LIMIT_KEYS]
    if all(v is None for v in vectors):
        return ""
    rows = [
        [f"joint {i + 1}", *(text(None) if v is None else f"{v[i]:.4g}" for v in vectors)]
        for i in range(7)
    ]
    return "<h2>Joint limits</h2>\n" + table(["joint", *_LIMIT_HEADERS], rows)
