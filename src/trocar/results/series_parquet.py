"""How a run's time series is encoded as Parquet (``timeseries.parquet``).

The file stays a plain table that pandas (``pd.read_parquet``) and polars (``pl.read_parquet``)
read directly: one column per logged quantity, ``t`` and the float columns as doubles or
floats, ``phase`` as a dictionary-encoded string (a categorical in pandas). The size comes from
choices that lose nothing readers see:

- float columns named *exact* are float64, the others float32 (the caller says which; see
  :data:`trocar.task.writer.EXACT_FIELDS`, where each choice is argued);
- a column logged at a lower rate than the row rate (*sparse*: the replay state on every 10th
  row) stores its other rows as Parquet nulls, which cost a bit each (pandas reads them as NaN,
  polars as null; :func:`trocar.results.series.read_timeseries` as NaN);
- a float column with few distinct values (at most :data:`DICTIONARY_FRACTION` of its rows: the
  trocar point, constant unless the patient moves, the wall and rim flags, resting instruments)
  is dictionary-encoded, so that a value held for many rows costs a few bits per row; every
  other float column is byte-stream split (each byte of the values in its own stream), which
  lets zstd find the slowly changing high bytes of smooth signals;
- zstd at level :data:`ZSTD_LEVEL`, one row group (up to a million rows, 17 min at 1 kHz), so
  that each column compresses as one stream.

Measured on an rp3b physics run (58 257 rows, 87 columns): level 9 to 14 gains 4 % for 0.3 s
more CPU time per run; above 14 less than 0.2 % more. The same input gives the same bytes.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

import numpy as np
import numpy.typing as npt

#: zstd level of the time series (see the module docstring for the measurement).
ZSTD_LEVEL = 14
#: A float column with at most this fraction of distinct values among its rows is
#: dictionary-encoded (the others are byte-stream split).
DICTIONARY_FRACTION = 0.01


def parquet_bytes(
    data: Mapping[str, npt.ArrayLike],
    *,
    exact: Collection[str] = (),
    sparse: Collection[str] = (),
) -> bytes:
    """The Parquet file of a time series (see the module docstring).

    Args:
        data: Column arrays of equal length (numbers or strings), in column order.
        exact: Names of the float columns kept as float64 (the others are float32).
        sparse: Names of the float columns whose NaN rows are rows they were not logged on
            (stored as nulls).

    Returns:
        The file's bytes.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays: dict[str, pa.Array] = {}
    dictionary: list[str] = []
    for name, values in data.items():
        a = np.asarray(values)
        if a.dtype.kind in "US":
            arrays[name] = pa.array(a.astype(str)).dictionary_encode()
            dictionary.append(name)
            continue
        v: npt.NDArray[np.floating] = a.astype(np.float64 if name in exact else np.float32)
        mask = np.isnan(v) if name in sparse else None
        arrays[name] = pa.array(v, mask=mask)
        if few_values(v[~mask] if mask is not None else v):
            dictionary.append(name)
    table = pa.table(arrays)
    buffer = pa.BufferOutputStream()
    pq.write_table(
        table,
        buffer,
        compression="zstd",
        compression_level=ZSTD_LEVEL,
        use_dictionary=dictionary,
        use_byte_stream_split=[name for name in arrays if name not in dictionary],
        row_group_size=1 << 20,
    )
    return bytes(buffer.getvalue().to_pybytes())


def few_values(values: npt.NDArray[np.floating]) -> bool:
    """Whether ``values`` has at most :data:`DICTIONARY_FRACTION` distinct values (NaN one)."""
    n = values.shape[0]
    if n == 0:
        return False
    distinct = np.unique(values[~np.isnan(values)]).shape[0] + bool(np.isnan(values).any())
    return bool(distinct <= max(1.0, DICTIONARY_FRACTION * n))


__all__ = ["DICTIONARY_FRACTION", "ZSTD_LEVEL", "few_values", "parquet_bytes"]
