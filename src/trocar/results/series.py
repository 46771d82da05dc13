"""The logged time series of a run (``timeseries.csv.gz``), read back with the standard library.

The main job writes one row per logged 1 kHz tick: ``t`` [s], ``phase`` (a string) and float
columns (the RCM metrics, joint states, tip, shaft axis, fulcrum and flange points; the README,
"The run directory", lists them with their units).
The reader needs nothing but ``csv``, ``gzip`` and numpy, keeps what an interrupted run left and
says what it could not read.
"""

from __future__ import annotations

import csv
import gzip
import zlib
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import BoolArray, FloatArray


@dataclass(frozen=True)
class PhaseSpan:
    """One contiguous stretch of rows with the same phase name.

    Attributes:
        name: Phase name.
        start_s: Time of its first row [s].
        end_s: Time of the next phase's first row, or of its own last row plus one tick [s].
        rows: The rows of the time series it covers.
    """

    name: str
    start_s: float
    end_s: float
    rows: slice


@dataclass(frozen=True)
class TimeSeries:
    """The logged time series of a run: float columns by name and the phase of each row.

    Attributes:
        columns: Float columns by name (``t`` always among them), each of shape (n,).
        phase: Phase name of each row, shape (n,).
    """

    columns: Mapping[str, FloatArray]
    phase: npt.NDArray[np.str_]

    def __len__(self) -> int:
        """Number of rows."""
        return int(self.phase.shape[0])

    def __getitem__(self, name: str) -> FloatArray:
        """The float column ``name``."""
        return self.columns[name]

    def has(self, *names: str) -> bool:
        """Whether every column in ``names`` was logged."""
        return all(name in self.columns for name in names)

    @property
    def t(self) -> FloatArray:
        """Time of each row [s]."""
        return self.columns["t"]

    def in_phases(self, names: Collection[str]) -> BoolArray:
        """Mask of the rows whose phase is one of ``names``."""
        return np.isin(self.phase, list(names))

    def spans(self) -> tuple[PhaseSpan, ...]:
        """The phases in the order they were logged, each a contiguous span of rows."""
        n = len(self)
        if n == 0:
            return ()
        starts = [0, *(np.flatnonzero(self.phase[1:] != self.phase[:-1]) + 1).tolist()]
        ends = [*starts[1:], n]
        tick = float(np.median(np.diff(self.t))) if n > 1 else 0.0
        return tuple(
            PhaseSpan(
                name=str(self.phase[a]),
                start_s=float(self.t[a]),
                end_s=float(self.t[b]) if b < n else float(self.t[-1]) + tick,
                rows=slice(a, b),
            )
            for a, b in zip(starts, ends, strict=True)
        )


def read_timeseries(path: Path) -> tuple[TimeSeries | None, list[str]]:
    """Read ``timeseries.csv.gz`` (header row, ``phase`` a string, every other column a float).

    A run that was interrupted may leave the file cut short: the rows read before the damage are
    kept and a note says so. Empty cells read as NaN.

    Args:
        path: The gzip CSV file.

    Returns:
        The time series (None when it lacks a ``t`` or ``phase`` column) and notes for the reader.
    """
    notes: list[str] = []
    header: list[str] = []
    rows: list[list[str]] = []
    try:
        with gzip.open(path, "rt", newline="", encoding="utf-8") as stream:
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
    absent = [name for name in ("t", "phase") if name not in header]
    if absent or "t" not in columns:
        what = " or ".join(absent) or "numeric t"
        notes.append(f"{path.name} has no column {what}; no figures drawn.")
        return None, notes
    j = header.index("phase")
    phase = np.array([row[j] for row in complete], dtype=np.str_).reshape(len(complete))
    return TimeSeries(columns=columns, phase=phase), notes


def _floats(cells: list[str]) -> FloatArray:
    """The cells as floats, empty cells as NaN; raises ValueError on any other non-number."""
    try:
        return np.array(cells, dtype=np.float64).reshape(len(cells))
    except ValueError:
        return np.array([float(c) if c else np.nan for c in cells], dtype=np.float64)
