"""Time series as CSV: the reader of legacy ``timeseries.csv.gz`` files, and the CSV export.

Run directories written before Parquet hold ``timeseries.csv.gz`` (header row, ``phase`` a
string, every other column a float with 17 significant digits); :func:`read_csv_timeseries` reads
them for :func:`trocar.results.series.read_timeseries`. :func:`write_csv` writes any time series as
CSV (``trocar export RUN_DIR --csv``) with the same format, gzip-compressed when the name ends
in ``.gz``.
"""

from __future__ import annotations

import csv
import gzip
import io
import os
import zlib
from pathlib import Path

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.results.series_types import TimeSeries, series_from


def read_csv_timeseries(path: Path) -> tuple[TimeSeries | None, list[str]]:
    """Read a CSV time series (header row, ``phase`` a string, every other column a float).

    A run that was interrupted may leave the file cut short: the rows read before the damage are
    kept and a note says so. Empty cells read as NaN.

    Args:
        path: The CSV file (gzip-compressed when its name ends in ``.gz``).

    Returns:
        The time series (None when it lacks a ``t`` or ``phase`` column) and notes for the reader.
    """
    notes: list[str] = []
    header: list[str] = []
    rows: list[list[str]] = []
    try:
        opener = gzip.open if path.name.endswith(".gz") else open
        with opener(path, "rt", newline="", encoding="utf-8") as stream:
            reader = csv.reader(stream)
            header = next(reader, [])
            for row in reader:
                rows.append(row)
    except (OSError, EOFError, zlib.error, UnicodeDecodeError, csv.Error) as exc:
        notes.append(
            f"{path.name} is cut short or damaged ({exc}); the report shows the {len(rows)} "
            "rows read before that."
        )
    complete = [row for row in rows if len(row) == len(header)]
    if len(complete) < len(rows):
        notes.append(f"{len(rows) - len(complete)} rows of {path.name} with a wrong cell count.")
    columns: dict[str, FloatArray] = {}
    for j, name in enumerate(header):
        if name != "phase":
            try:
                columns[name] = _floats([row[j] for row in complete])
            except ValueError:
                notes.append(f"column {name} of {path.name} is not numeric; ignored.")
    j = header.index("phase") if "phase" in header else -1
    phase = (
        np.array([row[j] for row in complete], dtype=np.str_).reshape(len(complete))
        if j >= 0
        else None
    )
    return series_from(columns, phase, notes, path.name)


def write_csv(ts: TimeSeries, path: Path) -> Path:
    """Write ``ts`` as CSV: ``t``, ``phase``, then the other columns; floats with 17 digits.

    Args:
        ts: The time series.
        path: Output file; gzip-compressed when its name ends in ``.gz``.

    Returns:
        ``path``.
    """
    names = ["t", *(name for name in ts.columns if name != "t")]
    formatted = [np.char.mod("%.17g", ts[name]) for name in names]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([names[0], "phase", *names[1:]])
    for k in range(len(ts)):
        writer.writerow([formatted[0][k], ts.phase[k], *(f[k] for f in formatted[1:])])
    data = buffer.getvalue().encode()
    if path.name.endswith(".gz"):
        data = gzip.compress(data, compresslevel=6, mtime=0)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def _floats(cells: list[str]) -> FloatArray:
    """The cells as floats, empty cells as NaN; raises ValueError on any other non-number."""
    try:
        return np.array(cells, dtype=np.float64).reshape(len(cells))
    except ValueError:
        return np.array([float(c) if c else np.nan for c in cells], dtype=np.float64)


__all__ = ["read_csv_timeseries", "write_csv"]
