"""The process that serves ``trocar run --view``'s scene: :func:`serve`.

The run's tick loop is single-threaded Python, and viser's work (the scene's poses, comparing
them with what was sent, serialising and sending messages) holds the interpreter's lock: done in
the run's process it slowed the simulation by about the time it took. So the live view's server
lives in a child process (the other core) and the run only sends it a few small arrays per
update (:class:`~trocar.viewer.live.LiveView`). Messages on the queue, in order:

- ``("prepare", name, mode, fulcrum)``: draw the scene with the run's trocar point;
- ``("show", t, phase, q, hand_qpos, instrument_qpos, tip, axis, wall_force, slip, tip_ref)``:
  pose the scene;
- ``("poses",)``: answer with every body's drawn pose and the readout (tests);
- ``None``: stop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import RCM_PHASES
from trocar.sim.posing import ScenePoser
from trocar.viewer.cameras import CameraPresets
from trocar.viewer.replay_viewer import HOST, start_server
from trocar.viewer.scene import SceneView, ViewState

#: Wall time between redraws of the tip paths [s].
PATH_REDRAW_S = 1.0


class _Live:
    """The child's scene, readout and tip paths."""

    def __init__(self, port: int) -> None:
        self.server = start_server(port)
        self.poser = ScenePoser()
        self.view: SceneView | None = None
        self.cameras: CameraPresets | None = None
        self.readout = self.server.gui.add_markdown("starting")
        self.fulcrum = np.full(3, np.nan)
        self.planned: list[FloatArray] = []
        self.actual: list[FloatArray] = []
        self.shown = 0

    def prepare(self, name: str, mode: str, fulcrum: FloatArray | None) -> None:
        if fulcrum is not None:
            self.fulcrum = np.asarray(fulcrum, dtype=np.float64)
        self.view = SceneView(self.server, self.poser, self.fulcrum)
        self.cameras = CameraPresets(self.server, self.poser, self.fulcrum)
        self.cameras.add_buttons(self.server.gui)
        self.readout.content = f"**{name}** ({mode}): planning"

    def show(self, item: tuple[Any, ...], redraw_paths: bool) -> None:
        t, phase, q, hand, inst, tip, axis, force, slip, tip_ref = item
        if self.view is None or self.cameras is None:
            return
        self.view.show(ViewState(q, hand, inst, tip, axis, force))
        self.cameras.follow()
        if phase in RCM_PHASES:
            self.actual.append(np.asarray(tip))
            if tip_ref is not None:
                self.planned.append(np.asarray(tip_ref))
        if redraw_paths and self.actual:
            self.view.set_paths(np.array(self.planned), np.array(self.actual))
        self.readout.content = readout(self.fulcrum, t, phase, tip, axis, force, slip)
        self.shown += 1

    def poses(self) -> dict[str, Any]:
        frames = {} if self.view is None else self.view.frames
        return {
            "position": {b: np.array(f.position) for b, f in frames.items()},
            "wxyz": {b: np.array(f.wxyz) for b, f in frames.items()},
            "readout": self.readout.content,
            "host": self.server.get_host(),
            "shown": self.shown,
        }


def readout(
    fulcrum: FloatArray,
    t: float,
    phase: str,
    tip: FloatArray,
    axis: FloatArray,
    force: float,
    slip: float,
) -> str:
    """The live readout (Markdown): time, phase, e_rcm in the RCM phases, wall force, slip."""
    rcm = "-"
    if phase in RCM_PHASES and np.isfinite(fulcrum).all():
        d = fulcrum - tip
        e = float(np.linalg.norm(d - (d @ axis) * axis))
        rcm = f"{1e6 * e:.3f} um"
    slip_text = "-" if not np.isfinite(slip) else f"{1e3 * slip:.3f} mm"
    return (
        f"**live** t {t:.3f} s &nbsp; **phase** {phase or '-'}  \n**e_rcm** {rcm}  \n"
        f"**wall force** {force:.4f} N &nbsp; **slip** {slip_text}"
    )


def serve(inbox: Any, outbox: Any, port: int) -> None:
    """The child process: start the server, say its address, then follow the queue."""
    import time

    try:
        live = _Live(port)
    except Exception as error:  # the port cannot be bound: say so to the parent
        outbox.put(("error", str(error)))
        return
    outbox.put(("url", f"http://{HOST}:{live.server.get_port()}"))
    redraw = 0.0
    try:
        while (item := inbox.get()) is not None:
            if item[0] == "show":
                now = time.monotonic()
                live.show(item[1:], now >= redraw)
                if now >= redraw:
                    redraw = now + PATH_REDRAW_S
            elif item[0] == "prepare":
                live.prepare(*item[1:])
            elif item[0] == "poses":
                outbox.put(("poses", live.poses()))
    finally:
        live.server.stop()


__all__ = ["PATH_REDRAW_S", "readout", "serve"]
