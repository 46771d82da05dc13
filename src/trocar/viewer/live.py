"""``trocar run SCENARIO --view``: the scene of a running simulation in the browser.

:class:`LiveView` is a progress object of the run (:class:`trocar.task.progress.Progress`): the
tick loop hands it every tick's sample, and at most :data:`UPDATE_HZ` times per wall-clock second
it sends the sample's pose (arm, fingers, instruments, shaft, wall force, readouts, tip paths) to
the process that serves the scene (:mod:`trocar.viewer.live_server`, started here: the server's
work would otherwise hold the run's interpreter). Between updates a tick costs one clock
reading; an update costs putting a few small arrays on a queue (:attr:`LiveView.busy_s` adds up
the wall time of both). It passes every call on to the CLI's own progress display, when there is
one.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from collections.abc import Sequence
from types import TracebackType
from typing import Any

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.task.record import PhaseOutcome
from trocar.viewer.live_server import serve

#: Scene updates per wall-clock second at most.
UPDATE_HZ = 30.0
#: How long the server process may take to start [s].
START_TIMEOUT_S = 120.0


class LiveView:
    """The live scene of a run (see the module docstring).

    Args:
        port: TCP port on 127.0.0.1 (0: a free one).
        inner: The progress display to pass every call on to (None: none).
        clock: Wall clock [s].

    Raises:
        TrocarError: The server could not start (the port cannot be bound).
    """

    def __init__(self, *, port: int = 8080, inner: Any = None, clock: Any = time.perf_counter):
        """Start the server process with the model's scene; :attr:`url` is its address."""
        self.inner, self.clock = inner, clock
        self._started = clock()
        context = multiprocessing.get_context("spawn")  # no fork of a threaded process
        self._inbox, self._outbox = context.Queue(), context.Queue()
        self._process = context.Process(
            target=serve, args=(self._inbox, self._outbox, port), daemon=True
        )
        self._process.start()
        kind, value = self._reply("url")
        if kind == "error":
            self._process.join()
            raise TrocarError(f"the live view could not start: {value}")
        self.url: str = value
        self.updates = 0
        self.busy_s = 0.0
        self._due = 0.0
        self._first = self._last = 0.0

    def _reply(self, want: str) -> tuple[str, Any]:
        kind, value = self._outbox.get(timeout=START_TIMEOUT_S)
        if kind not in (want, "error"):
            raise RuntimeError(f"the live view's server answered {kind!r}, not {want!r}")
        return str(kind), value

    def __enter__(self) -> LiveView:
        """Enter the inner display's context."""
        if self.inner is not None:
            self.inner.__enter__()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        """Leave the inner display's context, say what the view cost and stop the server."""
        try:
            if self.inner is not None:
                self.inner.__exit__(kind, error, trace)
        finally:
            self.close()
        print(self.cost(), file=sys.stderr)

    def cost(self) -> str:
        """One line: the updates, their rate and the share of the wall time they took."""
        wall = max(self.clock() - self._started, 1e-9)
        span = max(self._last - self._first, 1e-9)  # from the first update to the last
        return (
            f"live view: {self.updates} updates ({(self.updates - 1) / span:.1f} per s while the "
            f"simulation ran), {self.busy_s:.2f} s in them ({100 * self.busy_s / wall:.1f} % of "
            f"{wall:.1f} s)"
        )

    def prepare(
        self, *, name: str, mode: str, rows: Sequence[str], fulcrum: FloatArray | None
    ) -> None:
        """Draw the scene with the run's trocar point (see ``RunProgress.prepare``)."""
        if self.inner is not None:
            self.inner.prepare(name=name, mode=mode, rows=rows, fulcrum=fulcrum)
        self._inbox.put(("prepare", name, mode, fulcrum))

    def phase_ended(self, outcome: PhaseOutcome) -> None:
        """Pass the phase on."""
        if self.inner is not None:
            self.inner.phase_ended(outcome)

    def tick(self, sample: WorldSample, previous: Command | None) -> None:
        """Send the scene's pose at most :data:`UPDATE_HZ` times per second (else just return)."""
        if self.inner is not None:
            self.inner.tick(sample, previous)
        now = self.clock()
        if now < self._due:
            return
        period = 1.0 / UPDATE_HZ  # on a fixed grid of wall time (late by a tick, not drifting)
        self._due = self._due + period if now - self._due < period else now + period
        s = sample  # the world senses fresh arrays every tick: they are sent as they are
        self._inbox.put(
            ("show", s.t, "" if previous is None else previous.phase, s.q, s.hand_qpos,
             s.instrument_qpos, s.tip, s.axis, s.wall_force, s.slip_m,
             None if previous is None else previous.tip_ref)
        )  # fmt: skip
        if not self.updates:
            self._first = now
        self._last = now
        self.updates += 1
        self.busy_s += self.clock() - now

    def shown(self) -> dict[str, Any]:
        """What the server shows once it has drawn every update sent so far.

        Keys: ``position`` and ``wxyz`` (body index -> the drawn pose), ``readout``, ``host`` and
        ``shown`` (the updates drawn).
        """
        self._inbox.put(("poses",))
        return dict(self._reply("poses")[1])

    def close(self) -> None:
        """Stop the server process (idempotent)."""
        if self._process.is_alive():
            self._inbox.put(None)
            self._process.join(timeout=30)
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()


__all__ = ["UPDATE_HZ", "LiveView"]
