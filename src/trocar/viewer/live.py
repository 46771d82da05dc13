"""``trocar run SCENARIO --view``: the scene of a running simulation in the browser.

:class:`LiveView` is a progress object of the run (:class:`trocar.task.progress.Progress`): the
tick loop hands it every tick's sample, and at most :data:`UPDATE_HZ` times per wall-clock second
it poses the scene of :mod:`trocar.viewer.scene` from the sample (arm, fingers, instruments,
shaft, wall force), updates the readouts and extends the tip paths. Between updates a tick costs
one clock reading, so the simulation is slowed only by the updates themselves
(:attr:`LiveView.busy_s` adds up their wall time). It passes every call on to the CLI's own
progress display, when there is one.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from types import TracebackType
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import RCM_PHASES
from trocar.sim.loop import Command
from trocar.sim.posing import ScenePoser
from trocar.sim.sample import WorldSample
from trocar.task.record import PhaseOutcome
from trocar.viewer.cameras import CameraPresets
from trocar.viewer.replay_viewer import HOST, start_server
from trocar.viewer.scene import SceneView, ViewState

#: Scene updates per wall-clock second at most.
UPDATE_HZ = 30.0
#: Wall time between redraws of the tip paths [s].
PATH_REDRAW_S = 1.0


class LiveView:
    """The live scene of a run (see the module docstring).

    Args:
        port: TCP port on 127.0.0.1 (0: a free one).
        inner: The progress display to pass every call on to (None: none).
        clock: Wall clock [s].
    """

    def __init__(self, *, port: int = 8080, inner: Any = None, clock: Any = time.perf_counter):
        """Start the server with the model's scene in its rest pose."""
        self.inner, self.clock = inner, clock
        self._started = clock()
        self.server = start_server(port)
        self.poser = ScenePoser()
        self.view: SceneView | None = None
        self.readout = self.server.gui.add_markdown("starting")
        self.updates = 0
        self.busy_s = 0.0
        self._due = 0.0
        self._redraw = 0.0
        self._planned: list[FloatArray] = []
        self._actual: list[FloatArray] = []
        self.fulcrum = np.full(3, np.nan)

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        return f"http://{HOST}:{self.server.get_port()}"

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
        return (
            f"live view: {self.updates} updates ({self.updates / wall:.1f} per s), "
            f"{self.busy_s:.2f} s in them ({100 * self.busy_s / wall:.1f} % of {wall:.1f} s)"
        )

    def prepare(
        self, *, name: str, mode: str, rows: Sequence[str], fulcrum: FloatArray | None
    ) -> None:
        """Draw the scene with the run's trocar point (see ``RunProgress.prepare``)."""
        if self.inner is not None:
            self.inner.prepare(name=name, mode=mode, rows=rows, fulcrum=fulcrum)
        if fulcrum is not None:
            self.fulcrum = np.asarray(fulcrum, dtype=np.float64)
        self.view = SceneView(self.server, self.poser, self.fulcrum)
        self.cameras = CameraPresets(self.server, self.poser, self.fulcrum)
        self.cameras.add_buttons(self.server.gui)
        self.readout.content = f"**{name}** ({mode}): planning"

    def phase_ended(self, outcome: PhaseOutcome) -> None:
        """Pass the phase on."""
        if self.inner is not None:
            self.inner.phase_ended(outcome)

    def tick(self, sample: WorldSample, previous: Command | None) -> None:
        """Update the scene at most :data:`UPDATE_HZ` times per second (else just return)."""
        if self.inner is not None:
            self.inner.tick(sample, previous)
        now = self.clock()
        if now < self._due or self.view is None:
            return
        period = 1.0 / UPDATE_HZ  # on a fixed grid of wall time (late by a tick, not drifting)
        self._due = self._due + period if now - self._due < period else now + period
        phase = "" if previous is None else previous.phase
        self.view.show(
            ViewState(sample.q, sample.hand_qpos, sample.instrument_qpos, sample.tip,
                      sample.axis, sample.wall_force)
        )  # fmt: skip
        self.cameras.follow()
        if phase in RCM_PHASES:
            self._actual.append(np.array(sample.tip))
            if previous is not None:
                self._planned.append(np.array(previous.tip_ref))
        if now >= self._redraw and self._actual:
            self._redraw = now + PATH_REDRAW_S
            self.view.set_paths(np.array(self._planned), np.array(self._actual))
        self.readout.content = self._text(sample, phase)
        self.updates += 1
        self.busy_s += self.clock() - now

    def _text(self, sample: WorldSample, phase: str) -> str:
        rcm = "-"
        if phase in RCM_PHASES and np.isfinite(self.fulcrum).all():
            d = self.fulcrum - sample.tip
            e = float(np.linalg.norm(d - (d @ sample.axis) * sample.axis))
            rcm = f"{1e6 * e:.3f} um"
        slip = "-" if not np.isfinite(sample.slip_m) else f"{1e3 * sample.slip_m:.3f} mm"
        return (
            f"**live** t {sample.t:.3f} s &nbsp; **phase** {phase or '-'}  \n**e_rcm** {rcm}  \n"
            f"**wall force** {sample.wall_force:.4f} N &nbsp; **slip** {slip}"
        )

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


__all__ = ["UPDATE_HZ", "LiveView"]
