"""Progress of the CLI's long commands on stderr: a live display on a terminal, else plain lines.

:class:`RunProgress` implements :class:`trocar.task.progress.Progress` for ``trocar run``. On a
terminal it keeps a rich ``Live`` display: the phase running (``phase k of N``), the simulated
time, the real-time factor, the RCM error now (the distance from the true trocar point to the
shaft line of the sample) and the wall force, and a table of the phases done with their status,
planning time and simulated duration. Without a terminal it prints one line per phase as it ends
(``pick: success, 10.17 s simulated, 21 ms planning``). The tick is called once per control tick
(1 kHz of simulated time) and costs a clock read until the next update is due (every
:data:`UPDATE_S` of wall time).

:func:`stage` reports one stage of a command (a benchmark): a spinner with the elapsed time on a
terminal, a line at its start and one at its end otherwise.

Everything goes to the console it is given (the CLI gives a stderr console), so that a command's
own output on stdout (a table, ``--json``) stays clean.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from trocar.geometry.arrays import FloatArray

if TYPE_CHECKING:
    from trocar.sim.loop import Command
    from trocar.sim.sample import WorldSample
    from trocar.task.record import PhaseOutcome

#: Least wall time between two updates of the live display's figures [s].
UPDATE_S = 0.1
#: Wall time over which the real-time factor is measured [s].
RATE_WINDOW_S = 1.0


def rcm_error(fulcrum: FloatArray, tip: FloatArray, axis: FloatArray) -> float:
    """Distance [m] from the trocar point to the shaft line through ``tip`` along ``axis``.

    ``e = |(p_F - p_T) - ((p_F - p_T) . a) a|`` for the unit axis ``a``.

    Args:
        fulcrum: The true trocar point (3,) [m] in W.
        tip: The instrument's tip (3,) [m] in W.
        axis: The shaft direction (3,) in W (normalised here).
    """
    a = axis / np.linalg.norm(axis)
    d = fulcrum - tip
    return float(np.linalg.norm(d - float(d @ a) * a))


def phase_line(outcome: PhaseOutcome) -> str:
    """One plain line for an ended phase: name, status, times and the reason of a failure.

    For example ``pick: success, 10.17 s simulated, 21 ms planning``; a skipped phase is
    ``insertion: skipped``.
    """
    if outcome.status == "skipped":
        return f"{outcome.name}: skipped"
    line = (
        f"{outcome.name}: {outcome.status}, {outcome.duration_s:.2f} s simulated,"
        f" {1e3 * outcome.planning_time_s:.0f} ms planning"
    )
    return f"{line}: {outcome.reason}" if outcome.reason else line


@dataclass(frozen=True)
class _Now:
    """The figures of the latest update of the live display."""

    t: float
    rcm_m: float | None
    wall_force_n: float
    rate: float | None


class RunProgress:
    """Progress of one ``trocar run`` on a console (see the module docstring).

    Use it as a context manager around the run; call :meth:`prepare` once the scenario is loaded
    (the display starts before, so that something shows while trocar imports and loads).

    Args:
        console: Where to write (the CLI gives a stderr console).
        title: What the run is called until :meth:`prepare` names it (the scenario argument).
        live: Whether to keep a live display; default whether ``console`` is a terminal.
        clock: Wall clock [s] (``time.monotonic``; tests give their own).
    """

    def __init__(
        self,
        console: Console,
        *,
        title: str,
        live: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """Keep the console; nothing is shown until the context is entered."""
        self.console = console
        self.title = title
        self.live = console.is_terminal if live is None else live
        self.clock = clock
        self.rows: tuple[str, ...] = ()
        self.fulcrum: FloatArray | None = None
        self.done: list[PhaseOutcome] = []
        self._started = clock()
        self._due = 0.0
        self._cursor = 0
        self._label: str | None = None
        self._now: _Now | None = None
        self._mark: tuple[float, float] | None = None
        self._rate: float | None = None
        self._live: Live | None = None

    def __enter__(self) -> RunProgress:
        """Start the live display (on a terminal)."""
        self._started = self.clock()
        if self.live:
            self._live = Live(
                get_renderable=self.render,
                console=self.console,
                refresh_per_second=4,
                transient=True,
                redirect_stdout=False,
            )
            self._live.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        """Stop the live display and, after a run that ended, say how long it took."""
        if self._live is not None:
            self._live.stop()
            self._live = None
        if error is None and self.done:
            wall = self.clock() - self._started
            simulated = sum(p.duration_s for p in self.done)
            self._say(
                f"{self.title}: {len(self.done)} phases in {wall:.1f} s wall,"
                f" {simulated:.2f} s simulated"
            )

    def prepare(
        self, *, name: str, mode: str, rows: Sequence[str], fulcrum: FloatArray | None
    ) -> None:
        """Name the run and the rows its phases will give; say it starts.

        Args:
            name: The scenario's name.
            mode: ``physics`` or ``kinematic``.
            rows: The names of the summary rows, in order (``phase k of N`` counts them).
            fulcrum: The true trocar point (3,) [m] in W, for the RCM error now (None: not shown).
        """
        self.title = f"{name} ({mode})"
        self.rows = tuple(rows)
        self.fulcrum = None if fulcrum is None else np.asarray(fulcrum, dtype=np.float64)
        if not self.live:
            first = self.rows[0] if self.rows else "the task"
            self._say(f"{self.title}: {len(self.rows)} phases, starting with {first}")

    def phase_ended(self, outcome: PhaseOutcome) -> None:
        """Record an ended phase (a row); without a terminal, print its line."""
        self.done.append(outcome)
        self._cursor = max(self._cursor, len(self.done))
        self._label = None
        self._mark = None
        if not self.live:
            self._say(phase_line(outcome))

    def tick(self, sample: WorldSample, previous: Command | None) -> None:
        """Update the figures at most every :data:`UPDATE_S` of wall time (else just return)."""
        if not self.live:
            return
        now = self.clock()
        if now < self._due:
            return
        self._due = now + UPDATE_S
        if previous is not None and previous.phase != self._label:
            self._label = previous.phase
            self._advance(previous.phase)
        if self._mark is None:
            self._mark = (now, sample.t)
        elif now - self._mark[0] >= RATE_WINDOW_S:
            self._rate = (sample.t - self._mark[1]) / (now - self._mark[0])
            self._mark = (now, sample.t)
        rcm = None
        if self.fulcrum is not None:
            rcm = rcm_error(self.fulcrum, sample.tip, sample.axis)
        self._now = _Now(t=sample.t, rcm_m=rcm, wall_force_n=sample.wall_force, rate=self._rate)

    def _advance(self, label: str) -> None:
        """Move the phase cursor forward to the next row named ``label`` (if there is one)."""
        for index in range(self._cursor, len(self.rows)):
            if self.rows[index] == label:
                self._cursor = index
                return

    def current(self) -> str:
        """What runs now, e.g. ``phase 4 of 12: approach, running``."""
        if not self.rows:
            return "loading trocar and the scenario ..."
        if self._cursor >= len(self.rows):
            return f"all {len(self.rows)} phases done, writing the run directory ..."
        name = self.rows[self._cursor]
        doing = "running" if self._label is not None else "planning ..."
        return f"phase {self._cursor + 1} of {len(self.rows)}: {name}, {doing}"

    def render(self) -> RenderableType:
        """The live display: the run, what runs now, its figures and the phases done."""
        wall = self.clock() - self._started
        head = Text.assemble((self.title, "bold"), f"  {self.current()}  ({wall:.0f} s wall)")
        parts: list[RenderableType] = [head]
        if self._now is not None:
            n = self._now
            rate = "-" if n.rate is None else f"{n.rate:.2f}"
            rcm = "-" if n.rcm_m is None else f"{n.rcm_m:.2e} m"
            parts.append(
                Text(
                    f"simulated {n.t:.2f} s   real-time factor {rate}   e_rcm {rcm}"
                    f"   wall force {n.wall_force_n:.2f} N"
                )
            )
        if self.done:
            table = Table(box=None, pad_edge=False)
            for header in ("phase", "status", "planning [ms]", "simulated [s]"):
                table.add_column(escape(header))
            for p in self.done:
                table.add_row(
                    escape(p.name),
                    p.status,
                    f"{1e3 * p.planning_time_s:.0f}",
                    f"{p.duration_s:.2f}",
                )
            parts.append(table)
        return Group(*parts)

    def _say(self, line: str) -> None:
        self.console.print(Text(line), soft_wrap=True, highlight=False)


@contextmanager
def stage(console: Console | None, text: str) -> Iterator[None]:
    """Report one stage of a command on ``console`` (None: silent).

    On a terminal a spinner with ``text`` shows while the stage runs; otherwise a line
    ``text ...`` is printed at its start. Either way ``text: done in X s`` is printed at its end.

    Args:
        console: Where to write (a stderr console), or None for nothing.
        text: What the stage does, e.g. ``bench sim: 10 runs in 2 processes``.
    """
    if console is None:
        yield
        return
    start = time.monotonic()
    if console.is_terminal:
        with console.status(escape(text) + " ..."):
            yield
    else:
        console.print(Text(f"{text} ..."), soft_wrap=True, highlight=False)
        yield
    elapsed = time.monotonic() - start
    console.print(Text(f"{text}: done in {elapsed:.1f} s"), soft_wrap=True, highlight=False)


__all__ = ["RATE_WINDOW_S", "UPDATE_S", "RunProgress", "phase_line", "rcm_error", "stage"]
