"""The study directory: what ran, each run, and the table of all runs.

::

    <out>/study.toml        the study definition (what ran; a resume checks it is the same)
    <out>/runs/<run_id>/    each run: its run directory (``run`` jobs), ``dry_run.json``
                            (``dry_run`` jobs), and ``row.json``, the run's row as gathered
    <out>/results.parquet   one row per run (seed, parameters, every summary metric, worker)
    <out>/summary.json      the study's statistics (the tables of the report)
    <out>/report.html       the tables beside the paper's, and the figures (``figures/``)

A run counts as finished when its ``row.json`` exists with a status other than ``error``; a
resumed study runs the others only (an ``error`` row is tried again).
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from trocar.experiments.rows import table_columns
from trocar.experiments.spec import StudyError, StudySpec, study_from_dict
from trocar.scenario.toml_writer import dumps
from trocar.task.rundir import write_atomic, write_json

STUDY_TOML, RUNS, RESULTS, SUMMARY, REPORT, ROW = (
    "study.toml",
    "runs",
    "results.parquet",
    "summary.json",
    "report.html",
    "row.json",
)


class StudyDirectory:
    """A study directory on disk (see the module docstring)."""

    def __init__(self, root: Path | str) -> None:
        """Refer to ``root`` (created by :meth:`prepare`)."""
        self.root = Path(root).resolve()
        self.runs = self.root / RUNS

    def prepare(self, spec: StudySpec) -> None:
        """Create the directory and write ``study.toml``, or check the one there is ``spec``.

        Raises:
            StudyError: The directory holds another study (or is a file).
        """
        path = self.root / STUDY_TOML
        text = dumps(spec.to_dict())
        if path.is_file():
            existing = self.load()
            if existing.to_dict() != study_from_dict(tomllib.loads(text)).to_dict():
                raise StudyError(
                    f"{self.root} holds another study ({existing.name}, {len(existing.runs)} "
                    "runs, or other options); choose another --out to start a new one"
                )
            return
        if self.root.exists() and (not self.root.is_dir() or any(self.root.iterdir())):
            raise StudyError(
                f"{self.root} exists and is not a study directory; choose another --out"
            )
        self.runs.mkdir(parents=True, exist_ok=True)
        write_atomic(path, text.encode())

    def load(self) -> StudySpec:
        """The study of ``study.toml``.

        Raises:
            StudyError: It is missing or not a study definition.
        """
        path = self.root / STUDY_TOML
        try:
            return study_from_dict(tomllib.loads(path.read_text(encoding="utf-8")))
        except (OSError, tomllib.TOMLDecodeError) as error:
            raise StudyError(f"cannot read {path}: {error}") from error

    def finished(self) -> dict[str, dict[str, Any]]:
        """Rows of the finished runs by run id (status other than ``error``)."""
        rows: dict[str, dict[str, Any]] = {}
        for path in sorted(self.runs.glob(f"*/{ROW}")):
            try:
                row = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError):
                continue
            if isinstance(row, dict) and row.get("status") != "error":
                rows[str(row["run_id"])] = row
        return rows

    def save_row(self, row: Mapping[str, Any]) -> None:
        """Write a gathered row to ``runs/<run_id>/row.json``."""
        folder = self.runs / str(row["run_id"])
        folder.mkdir(parents=True, exist_ok=True)
        write_json(folder / ROW, row)

    def write_results(self, rows: Sequence[Mapping[str, Any]]) -> Path:
        """Write ``results.parquet`` (one row per run, in the study's order)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        columns = table_columns(rows)
        table = pa.table({name: pa.array(cells) for name, cells in columns.items()})
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        path = self.root / RESULTS
        write_atomic(path, sink.getvalue().to_pybytes())
        return path

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """Write ``summary.json``."""
        path = self.root / SUMMARY
        write_json(path, summary)
        return path


def read_results(root: Path | str) -> list[dict[str, Any]]:
    """The rows of a study's ``results.parquet`` (NaN-free cells as Python values)."""
    import pyarrow.parquet as pq

    return list(pq.read_table(Path(root) / RESULTS).to_pylist())


__all__ = ["RESULTS", "RUNS", "STUDY_TOML", "StudyDirectory", "read_results"]
