"""The tick loop: the one place where a controller steps the world, with monitors that can stop it.

Each control tick ``k`` the loop

1. senses the world (:meth:`~trocar.sim.world.World.sense`, which also applies an attached wall),
2. asks every :class:`Monitor` whether to stop here (the first reason given ends the loop before
   the command of tick ``k``; the stop keeps the tripping sample),
3. asks the :class:`Controller` for the command of this tick and steps the world one period.

Row ``k`` of the :class:`TickLog` is the sample before the command of tick ``k`` and that command
(its torques as applied, after clipping). Logs of consecutive loops on one world join with ``+``
(their times continue, since the world's clock does). Every loop appends its log to the world's
:attr:`~trocar.sim.world.World.journal`, also when an exception or an interrupt ends it, so that
no tick that ran is lost.
"""

from __future__ import annotations

import operator
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from trocar.errors import interrupt_of
from trocar.geometry.arrays import FloatArray
from trocar.sim.sample import WorldSample, empty_arrays, logged_fields, row_strides
from trocar.sim.world import World


@dataclass(frozen=True, slots=True)
class Command:
    """A controller's command of one tick and what it logs about it.

    Attributes:
        tau: Arm joint torques (7,) [N m] (the world clips them to the limits).
        hand: Hand servo targets (4,) [rad] (``bh282.ACTUATOR_NAMES`` order).
        phase: Name of the task phase this tick belongs to.
        q_ref: Joint reference the torques track (7,) [rad] (after any correction).
        tip_ref: Planned tip (3,) [m] in W (NaN where there is no plan of the tip).
        q_error_max: Largest joint tracking error ``|q_ref - q|`` [rad].
        rcm_correction: Size of the RCM loop's aim offset [m] (0 when it does not run).
        saturated: Whether the controller scaled or clipped the torques.
        ik_failed: Whether a corrected reference had no IK solution (the plan was kept).
        tick_s: Wall time the controller took [s].
    """

    tau: FloatArray = field(metadata={"shape": (7,)})
    hand: FloatArray = field(metadata={"shape": (4,), "column": False})
    phase: str
    q_ref: FloatArray = field(metadata={"shape": (7,), "column": False})
    tip_ref: FloatArray = field(metadata={"shape": (3,)})
    q_error_max: float
    rcm_correction: float = 0.0
    saturated: bool = field(default=False, metadata={"column": False})
    ik_failed: bool = field(default=False, metadata={"column": False})
    tick_s: float = field(default=0.0, metadata={"column": False})


class Controller(Protocol):
    """Anything that turns a sample into a command, tick by tick."""

    def command(self, k: int, sample: WorldSample) -> Command:
        """The command of tick ``k`` (counted from the start of the loop) for ``sample``."""
        ...


class Monitor(Protocol):
    """Watches every sample and may stop the loop (a safety monitor, a settling check)."""

    name: str

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """A reason to stop at tick ``k`` (before its command), or None to go on.

        Args:
            k: Tick index from the start of the loop.
            sample: What the world senses now.
            previous: The command of tick ``k - 1`` (None at the first tick).
        """
        ...


@dataclass(frozen=True, slots=True)
class Stop:
    """Why a loop ended before its last tick.

    Attributes:
        monitor: The monitor's name.
        reason: What it said.
        tick: The tick it stopped at (the log has that many rows).
        sample: The sample it stopped on.
    """

    monitor: str
    reason: str
    tick: int
    sample: WorldSample


#: Sample fields kept in a log (all of them; the time series leaves out the hidden ones).
SAMPLE_FIELDS = tuple(f.name for f in fields(WorldSample))
#: Command fields kept in a log.
COMMAND_FIELDS = ("tau", "hand", "phase", "q_ref", "tip_ref", "q_error_max", "rcm_correction")
#: Log arrays that become time-series columns, in order.
LOGGED = (*logged_fields(WorldSample), *logged_fields(Command))
#: Row stride of the logged arrays written at a lower rate (the others: every row).
LOG_EVERY = {**row_strides(WorldSample), **row_strides(Command)}


@dataclass(frozen=True)
class TickLog:
    """Per-tick arrays of one or more loops (rows = ticks) and their counters.

    Attributes:
        arrays: One array per sample and command field (``t``, ``q``, ``tip``, ``tau``, ...),
            rows first.
        wall_s: Wall time of the loops [s].
        tick_s: Controller wall time of each tick (n,) [s].
        saturated_ticks: Ticks whose torques the controller scaled or clipped.
        ik_failures: Ticks whose corrected reference had no IK solution.
        warnings: MuJoCo warnings counted during the loops.
    """

    arrays: Mapping[str, npt.NDArray[np.generic]]
    wall_s: float = 0.0
    tick_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    saturated_ticks: int = 0
    ik_failures: int = 0
    warnings: int = 0

    @property
    def n(self) -> int:
        """Number of ticks."""
        return int(self.arrays["t"].shape[0]) if "t" in self.arrays else 0

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        """The array of one field."""
        return self.arrays[name]

    def __add__(self, other: TickLog) -> TickLog:
        """This log followed by ``other`` (arrays joined, counters added)."""
        return TickLog(
            arrays={k: np.concatenate([v, other.arrays[k]]) for k, v in self.arrays.items()},
            wall_s=self.wall_s + other.wall_s,
            tick_s=np.concatenate([self.tick_s, other.tick_s]),
            saturated_ticks=self.saturated_ticks + other.saturated_ticks,
            ik_failures=self.ik_failures + other.ik_failures,
            warnings=self.warnings + other.warnings,
        )


@dataclass(frozen=True)
class LoopResult:
    """A finished loop: its log and, if a monitor ended it early, why."""

    log: TickLog
    stop: Stop | None = None


def run_loop(
    world: World,
    controller: Controller,
    ticks: int,
    *,
    monitors: Sequence[Monitor] = (),
) -> LoopResult:
    """Step ``world`` with ``controller`` for ``ticks`` control periods (see the module docstring).

    Args:
        world: The physics world, wherever it is.
        controller: Gives each tick's command.
        ticks: Number of ticks at most (>= 0).
        monitors: Checked every tick before the command; the first that gives a reason stops it.

    Returns:
        The log of the ticks run and the stop, if any.
    """
    rows = _Rows(ticks)
    tick_s = np.zeros(ticks)
    saturated = ik_failed = 0
    warnings0 = world.mujoco_warnings
    previous: Command | None = None
    stop: Stop | None = None
    start = time.perf_counter()
    try:
        for k in range(ticks):
            sample = world.sense()
            for monitor in monitors:
                reason = monitor.check(k, sample, previous)
                if reason is not None:
                    stop = Stop(monitor=monitor.name, reason=reason, tick=k, sample=sample)
                    break
            if stop is not None:
                break
            command = controller.command(k, sample)
            world.step(command.tau, command.hand)
            tick_s[k] = command.tick_s
            rows.add(k, sample, command, world.tau)
            saturated += int(command.saturated)
            ik_failed += int(command.ik_failed)
            previous = command
    except SystemError as error:
        # A Ctrl-C inside a compiled call surfaces as a SystemError: it is still a Ctrl-C.
        if interrupt_of(error) is None:
            raise
        raise KeyboardInterrupt from None
    finally:
        # A loop that ends after a sense (a monitor stopped it) leaves a state with contacts
        # but no contact forces yet (see World.sense): finish it for whoever reads the world.
        world.complete()
        # Also on an exception or an interrupt: the ticks that ran are kept in the world's
        # journal (a row is one list append: a tick is logged whole or not at all). A Ctrl-C
        # that lands while they are being kept keeps them first, then stops the run.
        kept_in: list[TickLog] = []

        def keep() -> TickLog:
            n = rows.n
            kept = TickLog(
                arrays=rows.arrays(),
                wall_s=time.perf_counter() - start,
                tick_s=tick_s[:n].copy(),
                saturated_ticks=saturated,
                ik_failures=ik_failed,
                warnings=world.mujoco_warnings - warnings0,
            )
            world.journal.append(kept)
            kept_in.append(kept)
            return kept

        try:
            log = keep()
        except KeyboardInterrupt:
            if not kept_in:
                keep()
            raise
    return LoopResult(log=log, stop=stop)


def join_logs(logs: Sequence[TickLog]) -> TickLog:
    """The logs one after the other, as ``logs[0] + logs[1] + ...`` (one copy of each array).

    Joining many logs with ``+`` copies the rows joined so far at every step; this copies each
    row once. Logs of no ticks are left out; no logs at all give :func:`empty_log`.
    """
    kept = [log for log in logs if log.n]
    if len(kept) <= 1:
        return kept[0] if kept else empty_log()
    first = kept[0]
    return TickLog(
        arrays={k: np.concatenate([log.arrays[k] for log in kept]) for k in first.arrays},
        wall_s=sum(log.wall_s for log in kept),
        tick_s=np.concatenate([log.tick_s for log in kept]),
        saturated_ticks=sum(log.saturated_ticks for log in kept),
        ik_failures=sum(log.ik_failures for log in kept),
        warnings=sum(log.warnings for log in kept),
    )


def empty_log() -> TickLog:
    """A log of no ticks, with the array of every logged field shaped (0, ...)."""
    every = {**empty_arrays(WorldSample), **empty_arrays(Command)}
    return TickLog(arrays={name: every[name] for name in (*SAMPLE_FIELDS, *COMMAND_FIELDS)})


#: The fields of a log row in the order :class:`_Rows` writes them (the applied torques ``tau``
#: between the sample's fields and the rest of the command's).
_ROW_FIELDS = (*SAMPLE_FIELDS, "tau", *(name for name in COMMAND_FIELDS if name != "tau"))
_sample_values = operator.attrgetter(*SAMPLE_FIELDS)
_command_values = operator.attrgetter(*(name for name in COMMAND_FIELDS if name != "tau"))


class _Rows:
    """The per-tick log of one loop: each tick's sample, command and applied torques, kept as is.

    A tick costs one list append (the sample and the command are frozen and own their arrays);
    :meth:`arrays` stacks each field once at the end of the loop, with the dtype ``numpy.array``
    gives the values (float64 for floats and float arrays, bool for flags; the phase as a string
    array). :attr:`n` counts the rows written completely.
    """

    def __init__(self, ticks: int) -> None:
        self.ticks = ticks
        self._rows: list[tuple[object, ...]] = []

    @property
    def n(self) -> int:
        """Number of rows written."""
        return len(self._rows)

    def add(self, k: int, sample: WorldSample, command: Command, tau: FloatArray) -> None:
        """Write row ``k``: the sample's fields, the command's, and the torques as applied."""
        self._rows.append((*_sample_values(sample), tau, *_command_values(command)))

    def arrays(self) -> dict[str, npt.NDArray[np.generic]]:
        """The rows written, as arrays in field order (shaped (0, ...) when there are none)."""
        if not self._rows:
            empty = {**empty_arrays(WorldSample), **empty_arrays(Command)}
            return {name: empty[name] for name in (*SAMPLE_FIELDS, *COMMAND_FIELDS)}
        columns = dict(zip(_ROW_FIELDS, zip(*self._rows, strict=True), strict=True))
        out: dict[str, npt.NDArray[np.generic]] = {}
        for name in (*SAMPLE_FIELDS, *COMMAND_FIELDS):
            values = columns[name]
            first = values[0]
            if isinstance(first, str):
                out[name] = np.asarray(values, dtype=np.str_)
            elif isinstance(first, np.ndarray) and first.ndim:
                # Arrays of one shape: joined end to end, then shaped (n, ...); the same array
                # as numpy.array of the list, made faster.
                out[name] = np.concatenate(values).reshape(len(values), *first.shape)
            else:
                out[name] = np.array(values)
        return out


__all__ = [
    "COMMAND_FIELDS",
    "LOGGED",
    "LOG_EVERY",
    "SAMPLE_FIELDS",
    "Command",
    "Controller",
    "LoopResult",
    "Monitor",
    "Stop",
    "TickLog",
    "empty_log",
    "join_logs",
    "run_loop",
]
