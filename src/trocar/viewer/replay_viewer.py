"""``trocar view RUN_DIR``: a run replayed in the browser (viser, bound to 127.0.0.1).

:class:`ReplayViewer` serves the scene of :mod:`trocar.viewer.scene` posed from the run's log and
a GUI: a timeline slider (simulated time), play and pause, the playback speed (0.1x-10x), a jump
to the start of each phase, readouts of the time, the phase, the RCM error, the wall force and
the grasp slip, and camera presets (overview, the port, the hand camera). Playback advances the
timeline at :data:`FRAME_RATE` frames per wall-clock second, each ``speed / FRAME_RATE`` of
simulated time. While it plays, the readout text and the timeline slider are rewritten at most
:data:`READOUT_RATE` times per wall-clock second (the browser lays them out and paints them anew
each time: the slider at every frame cost the page about 0.08 of a core in software
rendering); the scene moves at every frame, and a paused timeline shows its time and readout at
once. :attr:`ReplayViewer.time` is the time shown.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import viser

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import RCM_PHASES
from trocar.sim.posing import ScenePoser
from trocar.viewer.cameras import CameraPresets
from trocar.viewer.page import viser_server
from trocar.viewer.replay import ReplayLog, load_replay
from trocar.viewer.scene import SceneView, ViewState

#: Playback frames per wall-clock second.
FRAME_RATE = 30.0
#: Readout and timeline-slider updates per wall-clock second at most while playing.
READOUT_RATE = 10.0
#: The host the viewer listens on: this computer only.
HOST = "127.0.0.1"
#: Speeds of the playback (simulated seconds per wall-clock second).
SPEED_MIN, SPEED_MAX = 0.1, 10.0
#: Intensities of the hemisphere (fill) and directional (key) lights that replace viser's
#: default lights and environment map, and where the key light shines from (world frame).
HEMI, KEY, KEY_FROM = 0.8, 4.3, (0.6, -0.4, 3.0)


def start_server(port: int) -> viser.ViserServer:
    """A viser server on ``127.0.0.1:port`` (0: any free port).

    Raises:
        TrocarError: The port is out of range or cannot be bound.
    """
    if not 0 <= port <= 65535:
        raise TrocarError(f"--port must be 0-65535, got {port}")
    try:
        server = viser_server(HOST, port or _free_port())
    except OSError as error:
        raise TrocarError(f"cannot listen on {HOST}:{port}: {error.strerror or error}") from error
    light(server.scene)
    return server


def light(scene: viser.SceneApi) -> None:
    """Light the scene cheaply: a key light and a sky light, no environment map, no shadows.

    viser's default image-based lighting makes the browser prefilter an environment map before
    its first frame: in software WebGL (no GPU) that alone took about 10 s. Shadows cost every
    frame, and so does every light, for every pixel covered: viser's two default directional
    lights are replaced by one directional key light from above the front and a hemisphere
    light (sky above, grey below), set to the picture the four of them gave (a mean difference
    of 1.8 of 255 per pixel in the overview).
    """
    scene.configure_environment_map(None)
    scene.configure_default_lights(enabled=False, cast_shadow=False)
    scene.add_light_hemisphere(
        "/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 90, 100), intensity=HEMI
    )
    scene.add_light_directional("/lights/key", intensity=KEY, position=KEY_FROM)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def set_value(handle: object, value: object) -> None:
    """Set a GUI handle's value (sent to the browsers; its update callbacks run here)."""
    # viser's value setter takes wider types than its getter returns, which mypy reads as a
    # read-only property.
    setattr(handle, "value", value)  # noqa: B010


def readout(log: ReplayLog, k: int) -> str:
    """The readout text of row ``k`` (Markdown)."""
    phase = str(log.phase[k])
    e = float(log.e_rcm[k])
    rcm = f"{1e6 * e:.3f} um" if phase in RCM_PHASES and np.isfinite(e) else "- (tip not in port)"
    force, slip = float(log.wall_force[k]), float(log.slip_m[k])
    return (
        f"**t** {log.t[k]:.3f} s &nbsp; **phase** {phase}  \n**e_rcm** {rcm}  \n"
        f"**wall force** {force:.4f} N &nbsp; **slip** "
        + ("-" if not np.isfinite(slip) else f"{1e3 * slip:.3f} mm")
    )


class ReplayViewer:
    """A run directory replayed in a viser server (see the module docstring).

    Args:
        run_dir: The run directory.
        port: TCP port on 127.0.0.1 (0: a free one).

    Raises:
        TrocarError: Not a run directory with a time series, or the port cannot be bound.
    """

    def __init__(self, run_dir: Path | str, *, port: int = 8080) -> None:
        """Read the log, start the server and build the scene and the GUI."""
        self.log = load_replay(run_dir)
        self.server = start_server(port)
        self.poser = ScenePoser()
        self.view = SceneView(self.server, self.poser, self.log.fulcrum)
        rcm = np.isin(self.log.phase, RCM_PHASES)
        self.view.set_paths(self.log.tip_ref, np.where(rcm[:, None], self.log.tip, np.nan))
        self.cameras = CameraPresets(self.server, self.poser, self.log.fulcrum)
        self._lock = threading.Lock()
        self._shown = -1
        self._time = float(self.log.t[0])
        self._readout_at, self._readout_row = -np.inf, -1
        self._slider_at = -np.inf
        self._build_gui()
        self.show(self._time)

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        return f"http://{HOST}:{self.server.get_port()}"

    def _build_gui(self) -> None:
        gui, log = self.server.gui, self.log
        t0, t1 = float(log.t[0]), max(float(log.t[-1]), float(log.t[0]) + 1e-3)
        self.readout = gui.add_markdown(readout(log, 0))
        self.timeline = gui.add_slider("time [s]", min=t0, max=t1, step=1e-3, initial_value=t0)
        self.timeline.on_update(lambda _: self._on_timeline())
        self.playing = gui.add_checkbox("play", False)
        self.playing.on_update(lambda _: self._on_play())
        self.speed = gui.add_slider(
            "speed [x]", min=SPEED_MIN, max=SPEED_MAX, step=0.1, initial_value=1.0
        )
        starts = {f"{s.name} @ {s.start_s:.2f} s": s.start_s for s in log.spans}
        self.phase_jump = gui.add_dropdown("jump to phase", list(starts))
        self.phase_jump.on_update(lambda _: self.seek(starts[str(self.phase_jump.value)]))
        self.cameras.add_buttons(gui)

    def _on_play(self) -> None:
        with self._lock:  # paused: the readout of the row shown, at once
            self._show_readout(self._shown, force=True)
        if not self.playing.value:  # and the slider at the time shown
            self._show_slider(force=True)

    @property
    def time(self) -> float:
        """The simulated time shown [s] (the slider's, which lags it while playing)."""
        return self._time

    def _on_timeline(self) -> None:
        self.show(float(self.timeline.value))

    def seek(self, t: float) -> None:
        """Move the timeline to simulated time ``t`` [s] (clamped to the run)."""
        set_value(self.timeline, float(np.clip(t, self.timeline.min, self.timeline.max)))

    def show(self, t: float) -> int:
        """Pose the scene at simulated time ``t`` [s]; returns the row shown."""
        with self._lock:
            self._time = float(t)
            k = self.log.row_at(t)
            if k != self._shown:
                q, hand, inst = self.log.state(k)
                self.view.show(
                    ViewState(q, hand, inst, self.log.tip[k], self.log.axis[k],
                              float(self.log.wall_force[k]))
                )  # fmt: skip
                self.cameras.follow()
                self._shown = k
            self._show_readout(k, force=not self.playing.value)
            return k

    def _show_readout(self, k: int, *, force: bool) -> None:
        """Write row ``k``'s readout (while playing, at most :data:`READOUT_RATE` per second)."""
        now = time.perf_counter()
        if k < 0 or k == self._readout_row:
            return
        if force or now - self._readout_at >= 1.0 / READOUT_RATE:
            self.readout.content = readout(self.log, k)
            self._readout_at, self._readout_row = now, k

    def _show_slider(self, *, force: bool) -> None:
        """Move the slider to :attr:`time` (playing: at most :data:`READOUT_RATE` a second)."""
        now = time.perf_counter()
        if force or now - self._slider_at >= 1.0 / READOUT_RATE:
            self._slider_at = now
            if float(self.timeline.value) != self._time:
                set_value(self.timeline, self._time)

    def step(self) -> None:
        """One playback frame: advance the time by ``speed / FRAME_RATE`` when playing.

        At the end of the run the playback stops there.
        """
        if not self.playing.value:
            return
        t = self._time + float(self.speed.value) / FRAME_RATE
        end = t >= self.timeline.max
        self.show(min(t, float(self.timeline.max)))
        if end:
            set_value(self.playing, False)  # which moves the slider to the end
        else:
            self._show_slider(force=False)

    def serve_forever(self) -> None:
        """Play at :data:`FRAME_RATE` until interrupted (Ctrl-C), then stop the server."""
        try:
            self.serve(None)
        finally:
            self.close()

    def serve(self, seconds: float | None) -> None:
        """Play at :data:`FRAME_RATE` for ``seconds`` of wall time (None: until interrupted).

        The frames keep to a fixed grid of wall time, so a late frame is made up by sleeping
        less after it (at most one frame is made up: no bursts after a stall).
        """
        period = 1.0 / FRAME_RATE
        start = due = time.perf_counter()
        while seconds is None or time.perf_counter() - start < seconds:
            self.step()
            due += period
            delay = due - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)
            elif delay < -period:
                due = time.perf_counter()

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


def tip_range(log: ReplayLog) -> FloatArray:
    """The tip's logged extent (2, 3) [m] (min and max rows)."""
    return np.array([np.nanmin(log.tip, axis=0), np.nanmax(log.tip, axis=0)])


__all__ = ["FRAME_RATE", "HOST", "READOUT_RATE", "ReplayViewer", "readout", "start_server"]
