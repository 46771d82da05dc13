"""The studies by name, and what a finished study writes: ``summary.json`` and ``report.html``.

Each study module (:mod:`~trocar.experiments.table1`, :mod:`~trocar.experiments.table2`,
:mod:`~trocar.experiments.ports`, :mod:`~trocar.experiments.sweep`) defines its runs
(``define``), its statistics from the rows (``summarise``), its report tables (``tables``) and
its figures (``figures``). :func:`finish_study` computes the statistics from the gathered rows
(the same rows as ``results.parquet``), adds what every study reports (runs, failures and their
errors, the workers that ran them) and writes the summary and the report.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from trocar.experiments import ports, sweep, table1, table2
from trocar.experiments.directory import REPORT, RESULTS, StudyDirectory, read_results
from trocar.experiments.execute import StudyRun
from trocar.experiments.spec import StudySpec
from trocar.results.metrics import PAPER
from trocar.task.rundir import write_atomic

MODULES: dict[str, ModuleType] = {
    "table1": table1,
    "table2": table2,
    "ports": ports,
    "sweep": sweep,
}
FIGURES = "figures"


def statistics(spec: StudySpec, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The study's own statistics of ``rows`` (what its report tables show)."""
    if spec.name == "sweep":
        return dict(sweep.summarise(rows, key=spec.options["key"], values=spec.options["values"]))
    return dict(MODULES[spec.name].summarise(rows))


def recompute(root: Path | str) -> dict[str, Any]:
    """The statistics of a study directory recomputed from its ``results.parquet`` alone.

    They equal the ``results`` of its ``summary.json`` (the numbers of its report): the check
    that every number of the report comes from the table of rows.
    """
    return statistics(StudyDirectory(root).load(), read_results(root))


def finish_study(spec: StudySpec, run: StudyRun, *, wall_s: float | None = None) -> dict[str, Any]:
    """Write ``summary.json`` and ``report.html`` of a study run; return the summary."""
    rows = run.rows
    failed = [r for r in rows if r.get("status") != "success"]
    summary: dict[str, Any] = {
        "study": spec.name,
        "options": dict(spec.options),
        "runs": len(spec.runs),
        "finished": len(rows),
        "resumed": run.resumed,
        "runs_failed": len(failed),
        "failures": [
            {"run_id": r["run_id"], "status": r.get("status"), "error": r.get("error")}
            for r in failed
        ],
        "workers": sorted({str(r.get("worker")) for r in rows if r.get("worker")}),
        "wall_s": wall_s,
        "results": statistics(spec, rows),
    }
    run.directory.write_summary(summary)
    write_report(run.directory.root, spec, summary, rows)
    return summary


def _table(title: str, headers: list[str], body: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
    lines = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in body
    )
    return f"<h2>{html.escape(title)}</h2>\n<table><tr>{head}</tr>{lines}</table>\n"


def write_report(
    root: Path, spec: StudySpec, summary: dict[str, Any], rows: Sequence[Mapping[str, Any]]
) -> Path:
    """Write ``report.html``: the study's tables and figures, the failures, the sources."""
    module = MODULES[spec.name]
    figure_dir = root / FIGURES
    figure_dir.mkdir(exist_ok=True)
    parts = [
        f"<h1>trocar study {html.escape(spec.name)}</h1>",
        f"<p>{summary['finished']} of {summary['runs']} runs finished ({summary['resumed']} "
        f"from an earlier start), {summary['runs_failed']} not successful; workers: "
        f"{html.escape(', '.join(summary['workers']) or '-')}. Every number is recomputable "
        f"from <code>{RESULTS}</code> (one row per run), every row from its run directory "
        "under <code>runs/</code>. Paper: " + html.escape(PAPER) + ".</p>",
    ]
    for title, headers, body in module.tables(summary["results"]):
        parts.append(_table(title, headers, body))
    for name, caption in module.figures(rows, summary["results"], figure_dir):
        parts.append(
            f'<figure><img src="{FIGURES}/{html.escape(name)}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    if summary["failures"]:
        body = [[f["run_id"], f["status"], f["error"] or ""] for f in summary["failures"]]
        parts.append(_table("Runs that did not succeed", ["run", "status", "error"], body))
    style = (
        "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 7px}"
        "th{background:#eee}img{max-width:100%}"
    )
    page = (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>trocar study {spec.name}"
        f"</title><style>{style}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n"
    )
    path = root / REPORT
    write_atomic(path, page.encode())
    return path


__all__ = ["MODULES", "finish_study", "recompute", "statistics", "write_report"]
