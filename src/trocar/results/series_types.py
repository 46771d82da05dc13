"""The values of a run's time series: :class:`TimeSeries` and its :class:`PhaseSpan` rows.

:func:`trocar.results.series.read_timeseries` reads them from a run directory.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass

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


__all__ = ["PhaseSpan", "TimeSeries", "series_from"]
