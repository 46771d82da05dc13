"""The HTML page of a run report: header, failure box, notes, tables, figures and footer.

The page is self-contained (inline CSS; the figures are relative links to ``figures/*.png``).
Every text taken from the run's files is escaped with :func:`html.escape`; every key of
``summary.json`` beyond ``status`` and ``phases`` is optional and shown where present. The
tables are those of :mod:`trocar.results.report_tables` (every mode) and
:mod:`trocar.results.report_physics` (physics blocks).
"""

from __future__ import annotations

from collections.abc import Sequence

from trocar import __version__
from trocar.results.html_format import as_dict, status, text
from trocar.results.plotting import FigureFile
from trocar.results.report_physics import (
    free_space_table,
    grasp_table,
    home_table,
    physics_table,
    place_table,
)
from trocar.results.report_tables import (
    SUMMARY,
    limits_table,
    metrics_table,
    phases_table,
    planner_table,
    rcm_table,
)
from trocar.results.series import TIMESERIES, TimeSeries

FIGURE_DIR = "figures"
__all__ = ["FIGURE_DIR", "SUMMARY", "TIMESERIES", "render_html"]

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


def _failure(summary: dict[str, object]) -> str:
    failure, state = as_dict(summary.get("failure")), summary.get("status")
    if state in (None, "success") and not failure:
        return ""
    if not failure and state != "failed":
        return (
            f'<div class="box notes"><b>Run status {text(state)}:</b> the run did not finish; '
            "the report shows what was logged.</div>\n"
        )
    word = "failed" if state in (None, "success", "failed", "error") else state
    phase = text(failure.get("phase", "not recorded"))
    reason = text(failure.get("reason", "not recorded"))
    return (
        f'<div class="box failure"><h2>Run {text(word)} in phase <code>{phase}</code></h2>'
        f"<p><b>Reason:</b> {reason}</p><p>The report shows what was logged before that.</p>"
        "</div>\n"
    )


def _figures(figures: Sequence[FigureFile]) -> str:
    parts = ["<h2>Figures</h2>\n"]
    for k, fig in enumerate(figures, start=1):
        if fig.path is None:
            parts.append(
                f"<p class=missing>{text(fig.title)}: not drawn ({text(fig.reason)}).</p>\n"
            )
            continue
        parts.append(
            f'<figure><img src="{FIGURE_DIR}/{text(fig.path.name)}" alt="{text(fig.title)}">'
            f"<figcaption><b>Figure {k}. {text(fig.title)}.</b> {text(fig.caption)}</figcaption>"
            "</figure>\n"
        )
    return "".join(parts)


def render_html(
    summary: dict[str, object],
    ts: TimeSeries | None,
    figures: Sequence[FigureFile],
    notes: Sequence[str],
    sections: Sequence[str] = (),
) -> str:
    """The report page: header, failure, notes, phase and metric tables, figures, footer.

    ``sections`` are extra HTML sections put before the figures: seeing the run
    (:mod:`trocar.results.report_video`), perception (:mod:`trocar.results.report_perception`).
    """
    scenario, mode = text(summary.get("scenario", "unknown")), text(summary.get("mode", "unknown"))
    title = f"trocar run: {scenario} ({mode})"
    state = text(summary.get("status", "unknown"))
    created = text(summary.get("created_utc", "unknown"))
    sub = f"status {status(summary.get('status'))} &middot; created {created}"
    if "seed" in summary:
        sub += f" &middot; seed {text(summary['seed'])}"
    note_items = "".join(f"<li>{text(n)}</li>" for n in notes)
    body = [
        f"<h1>{title}</h1><p class=sub>{sub}</p>\n",
        _failure(summary),
        f'<div class="box notes"><b>Notes</b><ul>{note_items}</ul></div>\n' if notes else "",
        phases_table(summary, ts),
        rcm_table(summary, ts),
        metrics_table(summary, ts),
        grasp_table(summary),
        place_table(summary),
        home_table(summary),
        free_space_table(summary),
        physics_table(summary),
        planner_table(summary),
        limits_table(summary),
        *sections,
        _figures(figures),
        f"<footer>Run written by trocar {text(summary.get('trocar_version', 'unknown'))}; "
        f"report written by trocar {text(__version__)}.</footer>\n",
    ]
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{title}: {state}</title>"
        f"<style>{_CSS}</style></head><body>\n{''.join(body)}</body></html>\n"
    )
