"""The logged time series of a run (``timeseries.parquet``) and its one reader.

The main job writes one row per logged 1 kHz tick: ``t`` [s], ``phase`` (a string) and float
columns (the RCM metrics, joint states, tip, shaft axis, fulcrum and flange points; the README,
"The run directory", lists them with their units) as Parquet (zstd; float64 for the time, the
joint positions and the RCM geometry, float32 for the rest). pandas (``pd.read_parquet``) and
polars (``pl.read_parquet``) read the file directly. Every reader of a run's series in trocar
goes through :func:`read_timeseries`, which also reads the ``timeseries.csv.gz`` of run
directories written before Parquet (:mod:`trocar.results.series_csv`), and says what it could
not read instead of raising.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import BoolArray, FloatArray

#: The time-series file of a run directory.
TIMESERIES = "timeseries.parquet"
#: The time-series file of run directories written before Parquet (still read).
LEGACY_TIMESERIES = "timeseries.csv.gz"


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


def timeseries_path(run_dir: Path) -> Path:
    """The time-series file of ``run_dir``: Parquet, else a legacy CSV.gz that exists."""
    run_dir = Path(run_dir)
    legacy = run_dir / LEGACY_TIMESERIES
    parquet = run_dir / TIMESERIES
    return legacy if legacy.is_file() and not parquet.is_file() else parquet


def read_timeseries(path: Path) -> tuple[TimeSeries | None, list[str]]:
    """Read the time series of a run: ``timeseries.parquet`` (or a legacy ``timeseries.csv.gz``).

    Args:
        path: A run directory, or the time-series file itself.

    Returns:
        The time series (None when the file is missing, unreadable, or lacks a ``t`` or ``phase``
        column) and notes for the reader. Float32 columns come back as float64 (exactly the
        stored values); a column that is not numeric is left out with a note.
    """
    path = Path(path)
    if path.is_dir():
        path = timeseries_path(path)
    if path.name.endswith((".csv.gz", ".csv")):
        from trocar.results.series_csv import read_csv_timeseries

        return read_csv_timeseries(path)
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.is_file():
        return None, [f"The time series {path.name} is missing: no figures could be drawn."]
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        return None, [f"{path.name} is cut short or damaged ({exc}); no figures drawn."]
    notes: list[str] = []
    columns: dict[str, FloatArray] = {}
    for name in table.column_names:
        column = table.column(name)
        if name == "phase":
            continue
        if pa.types.is_floating(column.type) or pa.types.is_integer(column.type):
            columns[name] = np.asarray(column.to_numpy(), dtype=np.float64).reshape(len(table))
        elif pa.types.is_boolean(column.type):
            columns[name] = np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.float64)
        else:
            notes.append(f"column {name} of {path.name} is not numeric; ignored.")
    return series_from(columns, table_phase(table), notes, path.name)


def table_phase(table: object) -> npt.NDArray[np.str_] | None:
    """The ``phase`` column of a pyarrow table as strings (None when it has none)."""
    import pyarrow as pa

    assert isinstance(table, pa.Table)
    if "phase" not in table.column_names:
        return None
    phase = table.column("phase").cast(pa.string()).to_pylist()
    return np.array(["" if p is None else p for p in phase], dtype=np.str_).reshape(len(phase))


def series_from(
    columns: dict[str, FloatArray],
    phase: npt.NDArray[np.str_] | None,
    notes: list[str],
    name: str,
) -> tuple[TimeSeries | None, list[str]]:
    """The :class:`TimeSeries` of read columns (None, with a note, without ``t`` or ``phase``)."""
    absent = [c for c, there in (("t", "t" in columns), ("phase", phase is not None)) if not there]
    if absent or phase is None:
        notes.append(f"{name} has no column {' or '.join(absent)}; no figures drawn.")
        return None, notes
    return TimeSeries(columns=columns, phase=phase), notes
