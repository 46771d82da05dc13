"""The HTML page of a run report: header, failure box, notes, tables, figures and footer.

The page is self-contained (inline CSS; the figures are relative links to ``figures/*.png``).
Every text taken from the run's files is escaped with :func:`html.escape`; every key of
``summary.json`` beyond ``status`` and ``phases`` is optional and shown where present.
"""

from __future__ import annotations

import html
from collections.abc import Sequence

import numpy as np

from trocar import __version__
from trocar.geometry.arrays import FloatArray
from trocar.results.figures import MEASURED
from trocar.results.metrics import PAPER_TABLE_I, RCM_PHASES
from trocar.results.plotting import (
    FigureFile,
    format_length,
)
from trocar.results.series import TimeSeries

SUMMARY = "summary.json"
TIMESERIES = "timeseries.csv.gz"
FIGURE_DIR = "figures"
_LIMIT_KEYS = (
    "joint_position_min",
    "joint_position_max",
    "joint_speed_max",
    "joint_speed_datasheet",
)
_LIMIT_HEADERS = ("q min [rad]", "q max [rad]", "speed limit [rad/s]", "data sheet [rad/s]")


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1150px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.4}
h1{margin-bottom:.2em}.sub{color:#555;margin-top:0}
table{border-collapse:collapse;margin:.6em 0 1.2em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}
.success{color:#1b7e2c;font-weight:600}.failed{color:#b00020;font-weight:700}
.skipped{color:#888}.box{border-radius:6px;padding:.8em 1em;margin:1em 0}
.failure{border:2px solid #b00020;background:#fdecea}
.notes{border:1px solid #e0b000;background:#fff8e1}
figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{color:#333;font-size:.95em}.missing{color:#888}footer{color:#777;margin-top:3em}
"""


def as_dict(value: object) -> dict[str, object]:
    """``value`` if it is a JSON object, else ``{}``."""
    return value if isinstance(value, dict) else {}


def as_number(value: object) -> float | None:
    """``value`` as a float if it is a JSON number (not a boolean), else None."""
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def as_joint_vector(value: object) -> FloatArray | None:
    """``value`` as a float array (7,) if it is a list of 7 numbers, else None."""
    numbers = [as_number(v) for v in value] if isinstance(value, list) else []
    if len(numbers) != 7 or any(v is None for v in numbers):
        return None
    return np.array(numbers, dtype=np.float64)


def _e(value: object) -> str:
    """Escaped text of ``value``, a dash for None."""
    return "&ndash;" if value is None else html.escape(str(value))


def sig3(value: float | None, scale: float = 1.0) -> str:
    """``value / scale`` with 3 significant digits (HTML; powers of ten as superscripts)."""
    if value is None or not np.isfinite(value):
        return "&ndash;"
    text = f"{value / scale:#.3g}".rstrip(".")
    if "e" in text:
        mantissa, exponent = text.split("e")
        return f"{mantissa.rstrip('.')}&times;10<sup>{int(exponent)}</sup>"
    return text


def _table(headers: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "") -> str:
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>\n" for row in rows)
    return f'<table class="{cls}"><tr>{head}</tr>\n{body}</table>\n'


def _status(value: object) -> str:
    text = _e(value if isinstance(value, str) else "unknown")
    return f'<span class="{text}">{text}</span>'


def _failure(summary: dict[str, object]) -> str:
    failure, status = as_dict(summary.get("failure")), summary.get("status")
    if status in (None, "success") and not failure:
        return ""
    if not failure and status != "failed":
        return (
            f'<div class="box notes"><b>Run status {_e(status)}:</b> the run did not finish; '
            "the report shows what was logged.</div>\n"
        )
    word = "failed" if status in (None, "success", "failed", "error") else status
    phase = _e(failure.get("phase", "not recorded"))
    reason = _e(failure.get("reason", "not recorded"))
    return (
        f'<div class="box failure"><h2>Run {_e(word)} in phase <code>{phase}</code></h2>'
        f"<p><b>Reason:</b> {reason}</p><p>The report shows what was logged before that.</p>"
        "</div>\n"
    )


def _phases(summary: dict[str, object], ts: TimeSeries | None) -> str:
    phases = summary.get("phases")
    rows: list[list[str]] = []
    for entry in map(as_dict, phases if isinstance(phases, list) else []):
        planning, start, duration = (
            as_number(entry.get(k)) for k in ("planning_time_s", "start_s", "duration_s")
        )
        rows.append(
            [
                _e(entry.get("name", "?")),
                _status(entry.get("status")),
                sig3(planning, 1e-3),
                _e(None if start is None else f"{start:.3f}"),
                _e(None if duration is None else f"{duration:.3f}"),
                _e(entry.get("samples")),
                _e(entry.get("reason", "")),
            ]
        )
    source = f"from {SUMMARY}"
    if not rows and ts is not None:
        source = f"from the phase column of {TIMESERIES} ({SUMMARY} lists none)"
        for span in ts.spans():
            begin, length = f"{span.start_s:.3f}", f"{span.end_s - span.start_s:.3f}"
            samples = str(span.rows.stop - span.rows.start)
            rows.append([_e(span.name), _status(None), _e(None), begin, length, samples, ""])
    headers = ["phase", "status", "planning [ms]", "start [s]", "duration [s]", "samples"]
    if any(row[-1] for row in rows):
        headers.append("reason")
    else:
        rows = [row[:-1] for row in rows]
    return f"<h2>Phases</h2><p>Phases {source}.</p>\n" + _table(headers, rows)


def _stats(values: FloatArray) -> dict[str, object]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"n": 0}
    return {"mean_m": v.mean(), "std_m": v.std(), "max_m": v.max(), "n": v.size}


def _stats_from(ts: TimeSeries) -> dict[str, object]:
    """RCM statistics like the summary's, from the time series (when the summary has none)."""
    e = ts["e_rcm"]
    return {
        "pivoting": _stats(e[ts.in_phases(("pivot", "pivot_reverse"))]),
        "still": _stats(e[ts.in_phases(("still",))]),
        "all": _stats(e[ts.in_phases(RCM_PHASES)]),
        "per_phase": {p: _stats(e[ts.phase == p]) for p in dict.fromkeys(ts.phase.tolist())},
    }


def _rcm(summary: dict[str, object], ts: TimeSeries | None) -> str:
    rcm, source = as_dict(summary.get("rcm")), f"from {SUMMARY}"
    if not rcm and ts is not None and ts.has("e_rcm"):
        rcm, source = _stats_from(ts), f"computed from {TIMESERIES} ({SUMMARY} has none)"
    if not rcm:
        return "<h2>RCM error</h2><p class=missing>No RCM statistics recorded.</p>\n"
    paper = {**PAPER_TABLE_I, **as_dict(summary.get("paper"))}
    sets = [
        ("pivoting (pivot + pivot_reverse)", rcm.get("pivoting"), "pivoting"),
        ("inserted and still", rcm.get("still"), "still"),
        ("all RCM-constrained phases (all but approach)", rcm.get("all"), ""),
    ]
    sets += [(f"phase {k}", v, "") for k, v in as_dict(rcm.get("per_phase")).items()]
    rows = []
    for label, stats, key in sets:
        s = as_dict(stats)
        ours = [sig3(as_number(s.get(k)), 1e-6) for k in ("mean_m", "std_m", "max_m")]
        theirs = [sig3(as_number(paper.get(f"{key}_{k}")), 1e-6) for k in ("mean_m", "std_m")]
        paper_n = _e(paper.get(f"{key}_n"))
        rows.append([_e(label), *ours, _e(s.get("n")), *theirs, paper_n])
    headers = ["set", "mean [µm]", "std [µm]", "max [µm]", "n"]
    headers += ["paper mean [µm]", "paper std [µm]", "paper n"]
    return (
        f"<h2>RCM error</h2><p>Statistics of e_rcm {source}, {MEASURED}. The paper's Table I "
        "(10 runs) measured a distance to a plane that sees one component of the error only "
        "(REFERENCE section 7), so its values are optimistic.</p>\n" + _table(headers, rows)
    )


def _key_values(title: str, block: object) -> str:
    rows = []
    for key, value in as_dict(block).items():
        number = as_number(value)
        if isinstance(value, list):
            text = _e(", ".join(f"{v:.4g}" if as_number(v) is not None else str(v) for v in value))
        elif number is not None and key.endswith("_m"):
            text = _e(format_length(number))
        elif number is not None:
            text = f"{number:.4g}"
        else:
            text = _e(value)
        rows.append([_e(key), text])
    return f"<h2>{title}</h2>\n" + _table(["key", "value"], rows) if rows else ""


def _metrics(summary: dict[str, object]) -> str:
    manip = as_dict(summary.get("manipulability"))
    number = {key: as_number(summary.get(key)) for key in _METRIC_UNITS}
    found: dict[str, object] = {
        "manipulability min [-]": manip.get("min"),
        "manipulability mean [-]": manip.get("mean"),
    }
    for key, (label, unit) in _METRIC_UNITS.items():
        value = number[key]
        if value is not None:
            found[label] = format_length(value) if unit == "m" else f"{value:.4g}{unit}"
    return _key_values("Other metrics", {k: v for k, v in found.items() if v is not None})


_METRIC_UNITS = {
    "tip_error_max_m": ("tip tracking error max", "m"),
    "wall_force_max_n": ("wall force max", " N"),
    "wall_stiffness_n_per_m": ("wall stiffness lambda", " N/m"),
    "joint_speed_max_fraction": ("max joint speed / scenario limit", ""),
    "duration_s": ("simulated duration", " s"),
    "wall_time_s": ("wall time of the run", " s"),
}


def _grasp(summary: dict[str, object]) -> str:
    """The grasp table of a physics run (``summary.json`` ``grasp``), empty when there is none."""
    grasp = as_dict(summary.get("grasp"))
    if not grasp:
        return ""
    rows: list[list[str]] = []

    def add(label: str, text: str | None) -> None:
        if text is not None:
            rows.append([_e(label), text])

    def yes_no(key: str) -> str | None:
        value = grasp.get(key)
        return None if not isinstance(value, bool) else ("yes" if value else "no")

    def number(key: str, scale: float = 1.0, unit: str = "") -> str | None:
        value = as_number(grasp.get(key))
        return None if value is None else sig3(value, scale) + unit

    def length(key: str) -> str | None:
        value = as_number(grasp.get(key))
        return None if value is None else _e(format_length(value))

    success = grasp.get("success")
    if isinstance(success, bool):
        add("success", _status("success" if success else "failed"))
    if grasp.get("reason"):
        add("reason", _e(grasp.get("reason")))
    add("force closure", yes_no("force_closure"))
    add("Ferrari-Canny epsilon (l1, after closing)", number("epsilon"))
    forces = grasp.get("finger_forces_n")
    values = [as_number(v) for v in forces] if isinstance(forces, list) else []
    if values and all(v is not None for v in values):
        text = ", ".join(f"{v:.3g}" for v in values if v is not None)
        add("finger forces after closing (fingers 1, 2, 3)", _e(text) + " N")
    add("contacts after closing", _e(grasp["contacts"]) if "contacts" in grasp else None)
    add("slip max (whole run)", length("slip_max_m"))
    add("slip rotation max (whole run)", number("slip_max_rad", 1e-3, " mrad"))
    add("slip max during the grasp (lift and hold)", length("slip_max_m_in_grasp"))
    add("slip range while in the port", length("slip_in_port_range_m"))
    add("lifted height", length("lifted_height_m"))
    add("grasp duration", number("duration_s", unit=" s"))
    warnings = as_number(grasp.get("mujoco_warnings"))
    add("MuJoCo warnings during the grasp", None if warnings is None else f"{warnings:.0f}")
    if not rows:
        return ""
    return (
        f"<h2>Grasp</h2><p>The grasp of the instrument by the hand, from {SUMMARY}, measured in "
        "the simulation from the tactile cells and the contacts of the hand with the instrument "
        "(slip: the instrument's pose in the palm frame against the one at the end of closing)."
        "</p>\n" + _table(["quantity", "value"], rows)
    )


_PHYSICS_KEYS = (
    ("mujoco_warnings", "MuJoCo warnings (whole run)", 1.0, ""),
    ("controller_tick_p50_s", "controller tick compute time p50", 1e-6, " µs"),
    ("controller_tick_p99_s", "controller tick compute time p99", 1e-6, " µs"),
    ("real_time_factor", "real-time factor (simulated / wall time)", 1.0, ""),
    ("simulated_time_s", "simulated time", 1.0, " s"),
    ("saturated_ticks", "ticks with a saturated torque", 1.0, ""),
    ("torque_max_fraction", "largest |torque| / torque limit", 1.0, ""),
    ("joint_error_max_rad", "joint tracking error max", 1e-3, " mrad"),
    ("rcm_loop_ik_failures", "RCM loop IK failures", 1.0, ""),
    ("rim_force_max_n", "port rim contact force max (approach to retraction)", 1.0, " N"),
    ("rim_contact_s", "time the shaft touches the rim (approach to retraction)", 1.0, " s"),
    ("tip_roll_rad", "roll of the planned tip frame about the shaft", 1.0, " rad"),
)


def _physics(summary: dict[str, object]) -> str:
    """The physics keys of ``summary.json`` (simulation health, timing, RCM loop), if present."""
    rows: list[list[str]] = []
    loop = summary.get("rcm_loop")
    if isinstance(loop, str):
        rows.append(["RCM tracking loop", _e(loop)])
    for key, label, scale, unit in _PHYSICS_KEYS:
        value = as_number(summary.get(key))
        if value is not None:
            text = f"{value:.0f}" if scale == 1.0 and value == int(value) else sig3(value, scale)
            rows.append([_e(label), text + unit])
    note = summary.get("real_time_factor_note")
    if not rows:
        return ""
    extra = f" Real-time factor: {_e(note)}." if isinstance(note, str) else ""
    return f"<h2>Physics simulation</h2><p>From {SUMMARY}.{extra}</p>\n" + _table(
        ["quantity", "value"], rows
    )


def _limits(summary: dict[str, object]) -> str:
    limits = as_dict(summary.get("limits"))
    vectors = [as_joint_vector(limits.get(key)) for key in _LIMIT_KEYS]
    if all(v is None for v in vectors):
        return ""
    rows = [
        [f"joint {i + 1}", *(_e(None) if v is None else f"{v[i]:.4g}" for v in vectors)]
        for i in range(7)
    ]
    return "<h2>Joint limits</h2>\n" + _table(["joint", *_LIMIT_HEADERS], rows)


def _figures(figures: Sequence[FigureFile]) -> str:
    parts = ["<h2>Figures</h2>\n"]
    for k, fig in enumerate(figures, start=1):
        if fig.path is None:
            parts.append(f"<p class=missing>{_e(fig.title)}: not drawn ({_e(fig.reason)}).</p>\n")
            continue
        parts.append(
            f'<figure><img src="{FIGURE_DIR}/{_e(fig.path.name)}" alt="{_e(fig.title)}">'
            f"<figcaption><b>Figure {k}. {_e(fig.title)}.</b> {_e(fig.caption)}</figcaption>"
            "</figure>\n"
        )
    return "".join(parts)


def render_html(
    summary: dict[str, object],
    ts: TimeSeries | None,
    figures: Sequence[FigureFile],
    notes: Sequence[str],
) -> str:
    """The report page: header, failure, notes, phase and metric tables, figures, footer."""
    scenario, mode = _e(summary.get("scenario", "unknown")), _e(summary.get("mode", "unknown"))
    title = f"trocar run: {scenario} ({mode})"
    status = _e(summary.get("status", "unknown"))
    created = _e(summary.get("created_utc", "unknown"))
    sub = f"status {_status(summary.get('status'))} &middot; created {created}"
    if "seed" in summary:
        sub += f" &middot; seed {_e(summary['seed'])}"
    note_items = "".join(f"<li>{_e(n)}</li>" for n in notes)
    body = [
        f"<h1>{title}</h1><p class=sub>{sub}</p>\n",
        _failure(summary),
        f'<div class="box notes"><b>Notes</b><ul>{note_items}</ul></div>\n' if notes else "",
        _phases(summary, ts),
        _rcm(summary, ts),
        _metrics(summary),
        _grasp(summary),
        _key_values("Place (the instrument put back where it was picked)", summary.get("place")),
        _physics(summary),
        _key_values("Planner", summary.get("planner")),
        _limits(summary),
        _figures(figures),
        f"<footer>Run written by trocar {_e(summary.get('trocar_version', 'unknown'))}; "
        f"report written by trocar {_e(__version__)}.</footer>\n",
    ]
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{title}: {status}</title>"
        f"<style>{_CSS}</style></head><body>\n{''.join(body)}</body></html>\n"
    )
