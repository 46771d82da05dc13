"""What a replay of a run needs, read from its run directory: :class:`ReplayLog`.

The time series (read only through :func:`trocar.results.series.read_timeseries`) carries the arm
joints at every row and the finger joints and the instruments' free-body states on every 10th row
(the other rows read NaN); :func:`load_replay` holds each such value until its next logged row,
so that every row has a complete state. A run logged without them (the kinematic mode, or a run
of an older version) keeps the model's rest pose for what it lacks.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.results.series import PhaseSpan, TimeSeries, read_timeseries, timeseries_path


def timeseries_file(run_dir: Path) -> Path:
    """The time-series file of ``run_dir`` (:func:`trocar.results.series.timeseries_path`).

    Raises:
        TrocarError: The directory holds none.
    """
    path = timeseries_path(run_dir)
    if not path.is_file():
        raise TrocarError(f"{run_dir} is not a run directory with a time series ({path.name})")
    return path


def held(values: FloatArray) -> FloatArray:
    """Rows (n, k) with each all-NaN row replaced by the last row before it that was logged.

    Rows before the first logged one stay NaN.
    """
    logged = ~np.all(np.isnan(values), axis=1)
    index = np.where(logged, np.arange(len(values)), 0)
    np.maximum.accumulate(index, out=index)
    out = values[index]
    out[: int(np.argmax(logged)) if logged.any() else len(values)] = np.nan
    return np.asarray(out, dtype=np.float64)


def _block(series: TimeSeries, name: str, width: int) -> FloatArray | None:
    names = (
        [f"{name}_{c}" for c in "xyz"] if width == 3 else [f"{name}{j + 1}" for j in range(width)]
    )
    if not series.has(*names):
        return None
    return np.column_stack([series[c] for c in names])


@dataclass(frozen=True)
class ReplayLog:
    """A run's logged state, one complete row per logged tick (SI units, world frame).

    Attributes:
        t: Time of each row (n,) [s].
        phase: Phase of each row (n,).
        q: Arm joints (n, 7) [rad].
        hand_qpos: Finger joints (n, 8) [rad], or None when not logged.
        instrument_qpos: Instruments' free-joint states (n, 4, 7), or None when not logged.
        tip: Simulated instrument tip (n, 3) [m].
        tip_ref: Planned tip (n, 3) [m] (NaN where none is planned).
        axis: Unit shaft direction (n, 3).
        fulcrum: True trocar point (3,) [m].
        e_rcm: RCM error (n,) [m].
        wall_force: Wall force magnitude (n,) [N].
        slip_m: Grasp slip (n,) [m] (NaN with no grasp).
        spans: The phases in order.
    """

    t: FloatArray
    phase: npt.NDArray[np.str_]
    q: FloatArray
    hand_qpos: FloatArray | None
    instrument_qpos: FloatArray | None
    tip: FloatArray
    tip_ref: FloatArray
    axis: FloatArray
    fulcrum: FloatArray
    e_rcm: FloatArray
    wall_force: FloatArray
    slip_m: FloatArray
    spans: tuple[PhaseSpan, ...]

    def __len__(self) -> int:
        """Number of rows."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last row [s]."""
        return float(self.t[-1])

    def row_at(self, t: float) -> int:
        """The last row at or before time ``t`` [s] (the first row before the start)."""
        return int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self) - 1))

    def state(self, k: int) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Arm joints, finger joints and instrument states of row ``k`` (None where not logged)."""
        hand = None if self.hand_qpos is None else self.hand_qpos[k]
        inst = None if self.instrument_qpos is None else self.instrument_qpos[k]
        if hand is not None and np.isnan(hand).any():
            hand = None
        if inst is not None and np.isnan(inst).any():
            inst = None
        return self.q[k], hand, inst


def load_replay(run_dir: Path | str) -> ReplayLog:
    """Read what a replay needs from a run directory (see the module docstring).

    Raises:
        TrocarError: No time series, or one without the arm joints, the tip or any row.
    """
    path = timeseries_file(Path(run_dir))
    series, notes = read_timeseries(path)
    if series is None or len(series) == 0:
        raise TrocarError(f"{path} holds no rows to replay: {' '.join(notes) or 'empty'}")
    blocks = {name: _block(series, name, w) for name, w in (("q", 7), ("tip", 3), ("axis", 3))}
    missing = [name for name, b in blocks.items() if b is None]
    if missing:
        raise TrocarError(f"{path} lacks the columns of {', '.join(missing)}; cannot replay")
    n = len(series)
    nan = np.full(n, np.nan)
    hand = _block(series, "hand_qpos", 8)
    inst = _block(series, "instrument_qpos", 28)
    tip_ref = _block(series, "tip_ref", 3)
    fulcrum = _block(series, "fulcrum", 3)
    return ReplayLog(
        t=series.t,
        phase=series.phase,
        q=np.asarray(blocks["q"]),
        hand_qpos=None if hand is None else held(hand),
        instrument_qpos=None if inst is None else held(inst).reshape(n, 4, 7),
        tip=np.asarray(blocks["tip"]),
        tip_ref=np.full((n, 3), np.nan) if tip_ref is None else tip_ref,
        axis=np.asarray(blocks["axis"]),
        fulcrum=np.full(3, np.nan) if fulcrum is None else fulcrum[0],
        e_rcm=series.columns.get("e_rcm", nan),
        wall_force=series.columns.get("wall_force", nan),
        slip_m=series.columns.get("slip_m", nan),
        spans=series.spans(),
    )


__all__ = ["ReplayLog", "held", "load_replay", "timeseries_file"]
