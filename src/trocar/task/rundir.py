"""Run directories: created once, written atomically, never left without a summary.

A run directory ``runs/<UTC yyyymmdd-HHMMSS>-<scenario>/`` (or a directory given by the user)
holds ``scenario.toml``, ``summary.json``, ``timeseries.parquet`` and the report. Every file is
written to a temporary name and renamed, so a reader never sees a half-written file.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Collection, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError


class RunDirectoryError(TrocarError, OSError):
    """The run directory cannot be created or already holds a run."""


def utc_stamp(now: datetime | None = None) -> str:
    """UTC time as ``yyyymmdd-HHMMSS``."""
    return (now or datetime.now(UTC)).strftime("%Y%m%d-%H%M%S")


def create_run_dir(scenario_name: str, out: Path | None, root: Path = Path("runs")) -> Path:
    """Create the run directory and return it.

    Args:
        scenario_name: Used in the default name (non-alphanumerics become ``_``).
        out: Explicit directory; it may exist only if empty.
        root: Parent of the default ``<UTC stamp>-<scenario>`` directory.

    Raises:
        RunDirectoryError: ``out`` exists and is not an empty directory, or creation fails.
    """
    if out is None:
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", scenario_name) or "run"
        out = root / f"{utc_stamp()}-{safe}"
        suffix = 1
        while out.exists():
            suffix += 1
            out = root / f"{utc_stamp()}-{safe}-{suffix}"
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunDirectoryError(
            f"run directory {out} already exists and is not empty; choose another --out"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunDirectoryError(f"cannot create run directory {out}: {error}") from error
    return out


def write_atomic(path: Path, data: bytes) -> None:
    """Write bytes to ``path`` through a temporary file and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def plain(value: Any) -> Any:
    """``value`` as plain JSON values: numpy arrays and scalars converted, NaN and inf as None."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write_json(path: Path, payload: Mapping[str, Any]) -> None:
    """Write JSON (numpy values converted, NaN and infinity as null) atomically."""
    write_atomic(path, (json.dumps(plain(payload), indent=2) + "\n").encode())


def write_timeseries(
    path: Path,
    data: Mapping[str, npt.ArrayLike],
    *,
    exact: Collection[str] = (),
    sparse: Collection[str] = (),
) -> None:
    """Write the time series as Parquet, one column per entry of ``data``, in order, atomically.

    The encoding is :func:`trocar.results.series_parquet.parquet_bytes`: the float columns named
    in ``exact`` as float64 (bit for bit), the others as float32; the NaN rows of the columns
    named in ``sparse`` (logged at a lower rate) as nulls; zstd.

    Args:
        path: Output file (``.parquet``).
        data: Column arrays of equal length (numbers or strings), in column order.
        exact: Names of the float columns kept as float64.
        sparse: Names of the float columns logged on some rows only (NaN on the others).
    """
    from trocar.results.series_parquet import parquet_bytes

    write_atomic(path, parquet_bytes(data, exact=exact, sparse=sparse))
