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

from pathlib import Path

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.results.series_types import PhaseSpan, TimeSeries, series_from

#: The time-series file of a run directory.
TIMESERIES = "timeseries.parquet"
#: The time-series file of run directories written before Parquet (still read).
LEGACY_TIMESERIES = "timeseries.csv.gz"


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


__all__ = [
    "LEGACY_TIMESERIES",
    "TIMESERIES",
    "PhaseSpan",
    "TimeSeries",
    "read_timeseries",
    "timeseries_path",
]
