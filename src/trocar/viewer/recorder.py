"""``trocar run --video``: the video rendered while the run goes, in a second process.

:class:`VideoRecorder` is a progress object of the run (:class:`trocar.task.progress.Progress`).
The tick loop is single-threaded, so the frames are drawn and encoded by a child process (the
other core): for every ``1 / fps`` of simulated time the recorder sends it the state of that
moment, chosen as :func:`~trocar.viewer.video.render_video` chooses it from the log (the last
tick at or before the frame's time; the finger joints and the instruments held from the last
tick the time series logs them on, every :data:`~trocar.sim.sample.REPLAY_EVERY`-th), with the
caption's phase and RCM error. The time series labels the ticks of a phase's own steps (the
grasp's descend, close, lift) with the phase (pick): a label that is no row of the run's summary
stands for the last one that is. So the file is the one ``trocar video`` renders, and a run costs
only the sending (a few small arrays 30 times per simulated second) and, at its end, the frames
the child has not drawn yet. It passes every call on to the CLI's own progress display.
"""

from __future__ import annotations

import multiprocessing
import resource
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.rcm.metrics import rcm_error
from trocar.results.report_video import VIDEO
from trocar.sim.loop import Command
from trocar.sim.sample import REPLAY_EVERY, WorldSample
from trocar.task.record import PhaseOutcome
from trocar.viewer.video import CAMERAS, Camera, VideoResult, check_options
from trocar.viewer.video_worker import draw

#: One frame for the child: time [s], phase, RCM error [m], arm, fingers, instruments.
Frame = tuple[float, str, float, FloatArray, FloatArray | None, FloatArray | None]


class VideoRecorder:
    """Renders ``RUN_DIR/video.mp4`` while the run goes (see the module docstring).

    Args:
        inner: The progress display to pass every call on to (None: none).
        camera, fps, size: As for :func:`~trocar.viewer.video.render_video`.
    """

    def __init__(
        self,
        *,
        inner: Any = None,
        camera: Camera = "overview",
        fps: float = 30.0,
        size: tuple[int, int] = (640, 360),
    ) -> None:
        """Check the options; the child starts with :meth:`prepare`."""
        check_options(fps, size)
        if camera not in CAMERAS:
            raise TrocarError(f"--camera must be one of {', '.join(CAMERAS)}; got {camera!r}")
        self.inner, self.camera, self.fps, self.size = inner, camera, fps, size
        self._dir = Path(tempfile.mkdtemp(prefix="trocar-video-"))
        self.part = self._dir / VIDEO
        self.fulcrum = np.full(3, np.nan)
        self._process: Any = None
        self._queue: Any = None
        self.frames = 0
        self._t0 = np.nan
        self._row = 0
        self._last: WorldSample | None = None
        self._held: WorldSample | None = None
        self._due = np.inf
        self._phase = ""
        self.rows: frozenset[str] = frozenset()
        self._started = time.perf_counter()
        self.wait_s = float("nan")
        #: Why the child drew no complete video ("" while it works).
        self.failed = ""

    def __enter__(self) -> VideoRecorder:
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
        """Leave the inner display's context and let the child draw what is left.

        A run that raised (an internal error, an interrupt) keeps the video of what ran in its
        run directory (the exception's ``run_dir``), and the temporary folder goes.
        """
        try:
            if self.inner is not None:
                self.inner.__exit__(kind, error, trace)
        finally:
            self.stop()
            if error is not None:
                run_dir = getattr(error, "run_dir", None)
                if run_dir is not None and self.frames and not self.failed and self.part.is_file():
                    shutil.move(str(self.part), Path(run_dir) / VIDEO)
                    print(f"video: {self.frames} frames of what ran: {Path(run_dir) / VIDEO}",
                          file=sys.stderr)  # fmt: skip
                shutil.rmtree(self._dir, ignore_errors=True)

    def prepare(
        self, *, name: str, mode: str, rows: Sequence[str], fulcrum: FloatArray | None
    ) -> None:
        """Start the child with the run's trocar point (see ``RunProgress.prepare``)."""
        if self.inner is not None:
            self.inner.prepare(name=name, mode=mode, rows=rows, fulcrum=fulcrum)
        if fulcrum is not None:
            self.fulcrum = np.asarray(fulcrum, dtype=np.float64)
        self.rows = frozenset(rows)
        context = multiprocessing.get_context("spawn")  # no fork of a threaded process
        self._queue = context.Queue()
        self._process = context.Process(
            target=draw,
            args=(self._queue, self.fulcrum, self.camera, self.size, self.fps, str(self.part)),
            daemon=True,
        )
        self._process.start()

    def phase_ended(self, outcome: PhaseOutcome) -> None:
        """Pass the phase on."""
        if self.inner is not None:
            self.inner.phase_ended(outcome)

    def tick(self, sample: WorldSample, previous: Command | None) -> None:
        """Send the frames due before this tick, then keep this tick's sample.

        Cheap on the ticks between frames: the world senses fresh arrays every tick, so the
        samples are kept by reference and read only when a frame is sent.
        """
        if self.inner is not None:
            self.inner.tick(sample, previous)
        if previous is not None and (not self.rows or previous.phase in self.rows):
            self._phase = previous.phase  # the phase the last tick ran in
        if self._last is None:
            self._t0 = self._due = float(sample.t)
        elif sample.t > self._due:
            self._send_until(float(sample.t))
        if self._row % REPLAY_EVERY == 0:  # the rows the time series logs them on
            self._held = sample
        self._last = sample
        self._row += 1

    def _send_until(self, t_next: float, *, last: bool = False) -> None:
        """Send the frames that show the last tick: those due before ``t_next``."""
        s, held = self._last, self._held
        if s is None or held is None or self._queue is None or self.failed:
            return
        if self._process is not None and not self._process.is_alive():
            self.failed = f"the video's process ended early (exit code {self._process.exitcode})"
            return
        t = float(s.t)
        e = float(rcm_error(self.fulcrum, s.tip, s.axis))
        while (self._due <= t + 1e-9 / self.fps) if last else (self._due < t_next):
            self._queue.put((t, self._phase, e, s.q, held.hand_qpos, held.instrument_qpos))
            self.frames += 1
            self._due = self._t0 + self.frames / self.fps  # as frame_times computes it

    def stop(self) -> None:
        """Send the last frames and wait for the child to finish the file."""
        if self._process is None:
            return
        start = time.perf_counter()
        self._send_until(np.inf, last=True)
        self._queue.put(None)
        self._process.join()
        if self._process.exitcode != 0:
            self.failed = (
                self.failed or f"the video's process failed (exit code {self._process.exitcode})"
            )
            self._queue.cancel_join_thread()  # nobody reads what is left in the pipe
        self._queue.close()
        self._process = None
        self.wait_s = time.perf_counter() - start

    def finish(self, run_dir: Path) -> VideoResult | None:
        """Move the video into ``run_dir``.

        None when nothing was recorded (no tick ran) or the child failed (:attr:`failed` says
        how; its error is printed on stderr): render the video from the log then.
        """
        self.stop()
        wall = time.perf_counter() - self._started
        if self.frames == 0 or self.failed or not self.part.is_file():
            shutil.rmtree(self._dir, ignore_errors=True)
            return None
        path = Path(run_dir) / VIDEO
        shutil.move(str(self.part), path)
        shutil.rmtree(self._dir, ignore_errors=True)
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        return VideoResult(
            path, self.frames, self.fps, self.size, wall, child.ru_utime + child.ru_stime,
            self.wait_s,
        )  # fmt: skip


__all__ = ["VideoRecorder"]
