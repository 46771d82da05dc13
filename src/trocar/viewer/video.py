"""An H.264 MP4 of a run, rendered offscreen from its log: :func:`render_video`.

One frame per ``1 / fps`` of simulated time, from the first logged row to the last: frame ``k``
shows the scene posed from the last logged row at or before ``t0 + k / fps`` (arm, fingers,
instruments; :class:`~trocar.sim.posing.ScenePoser`), drawn by MuJoCo's offscreen renderer
(:class:`~trocar.sim.render.Renderer`, shadows off, made cheap by
:func:`~trocar.sim.posing.cheap_rendering`, the phantom's boxes drawn as one mesh by
:func:`~trocar.sim.render_scene.video_scene`) from one of the :data:`CAMERAS`, with an
overlay of the time, the phase and the RCM error. ``"all"`` tiles the three views and the overlay
in a 2 x 2 grid of the same size. The encoder is the ffmpeg that ``imageio-ffmpeg`` ships
(libx264, preset :data:`PRESET`, yuv420p, one thread).
"""

from __future__ import annotations

import resource
import time
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.results.metrics import RCM_PHASES
from trocar.results.report_video import VIDEO
from trocar.sim.posing import ScenePoser, cheap_rendering
from trocar.sim.render import LookAt, Renderer
from trocar.sim.render_scene import video_scene
from trocar.viewer.overlay import Image8, overlay
from trocar.viewer.replay import ReplayLog, load_replay

Camera = Literal["overview", "port", "hand", "all"]
#: The views of ``--camera`` (``all`` tiles them).
CAMERAS: tuple[Camera, ...] = ("overview", "port", "hand", "all")
#: libx264's preset: veryfast took half the CPU of the default (medium) for a smaller file here.
PRESET = "veryfast"
#: The hand camera (the palm's left stereo camera).
HAND_CAMERA = "stereo_left"


@dataclass(frozen=True)
class VideoResult:
    """A written video.

    Attributes:
        path: The MP4 file.
        frames: Frames written.
        fps: Frames per second of simulated time.
        size: Frame (width, height) [px].
        wall_s: Wall time of rendering and encoding [s].
        cpu_s: CPU time of rendering and encoding [s]: this process's and the encoder's.
        wait_s: ``trocar run --video``: how long the run waited at its end for the frames not
            drawn yet [s] (NaN: rendered from the log).
    """

    path: Path
    frames: int
    fps: float
    size: tuple[int, int]
    wall_s: float
    cpu_s: float = float("nan")
    wait_s: float = float("nan")

    @property
    def frames_per_cpu_s(self) -> float:
        """Frames per second of CPU time (one core busy: the frame rate on one core)."""
        return self.frames / self.cpu_s if self.cpu_s > 0 else float("inf")

    def as_dict(self) -> dict[str, object]:
        """The result as JSON-ready values."""
        return {
            "path": str(self.path),
            "frames": self.frames,
            "fps": self.fps,
            "size": list(self.size),
            "wall_s": self.wall_s,
            "cpu_s": self.cpu_s,
            "wait_s": self.wait_s,
            "frames_per_wall_s": self.frames_per_s,
            "frames_per_cpu_s": self.frames_per_cpu_s,
        }

    @property
    def frames_per_s(self) -> float:
        """Frames rendered and encoded per second of wall time."""
        return self.frames / self.wall_s if self.wall_s > 0 else float("inf")


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` as (width, height) [px], each even and 16..3840.

    Raises:
        TrocarError: Any other text (names ``--size`` and what is allowed).
    """
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise TrocarError(f"--size must be WxH in pixels, e.g. 640x360; got {text!r}") from None
    if not (16 <= w <= 3840 and 16 <= h <= 3840 and w % 2 == 0 and h % 2 == 0):
        raise TrocarError(f"--size must be even widths and heights of 16-3840 px; got {text!r}")
    return w, h


def port_view(fulcrum: npt.ArrayLike) -> LookAt:
    """A close-up of the trocar point: 1 m away, from the side and above."""
    target = np.nan_to_num(np.asarray(fulcrum, dtype=np.float64), nan=0.0)
    return LookAt(target=(target[0], target[1], target[2]), distance=1.0,
                  azimuth_deg=135.0, elevation_deg=-30.0)  # fmt: skip


def frame_times(log: ReplayLog, fps: float) -> npt.NDArray[np.float64]:
    """Simulated times of the frames: ``t0 + k / fps`` up to the last logged row [s]."""
    t0, t1 = float(log.t[0]), float(log.t[-1])
    n = int(np.floor((t1 - t0) * fps + 1e-9)) + 1
    return t0 + np.arange(n) / fps


def caption(log: ReplayLog, k: int) -> list[str]:
    """The overlay of row ``k``: time, phase and the RCM error (:func:`caption_of`)."""
    return caption_of(float(log.t[k]), str(log.phase[k]), float(log.e_rcm[k]))


def caption_of(t: float, phase: str, e_rcm: float) -> list[str]:
    """The overlay of a moment: time [s], phase and the RCM error [m].

    The RCM error is shown in the phases with the tip in the port only: elsewhere the distance
    from the shaft to the trocar point is no RCM error.
    """
    inside = phase in RCM_PHASES and np.isfinite(e_rcm)
    rcm = f"{1e6 * e_rcm:.3f} um" if inside else "- (tip not in the port)"
    return [f"t {t:7.3f} s", f"phase {phase}", f"e_rcm {rcm}"]


#: A logged state: arm joints (7,), finger joints (8,) and instrument states (4, 7) (None: as
#: last drawn).
State = tuple[npt.ArrayLike, npt.ArrayLike | None, npt.ArrayLike | None]


class FrameSource:
    """Renders frames of a run from one view (or all, tiled).

    Args:
        fulcrum: The trocar point (3,) [m] (the port view looks at it).
        camera: One of :data:`CAMERAS`.
        size: Frame (width, height) [px].
    """

    def __init__(self, fulcrum: npt.ArrayLike, camera: Camera, size: tuple[int, int]) -> None:
        """Create the poser and the renderer."""
        if camera not in CAMERAS:
            raise TrocarError(f"--camera must be one of {', '.join(CAMERAS)}; got {camera!r}")
        self.camera, self.size = camera, size
        self.poser = ScenePoser(video_scene())
        cheap_rendering(self.poser.model)
        tile = (size[0] // 2, size[1] // 2) if camera == "all" else size
        self.renderer = Renderer(self.poser.model, *tile)
        self.views: dict[str, str | LookAt] = {
            "overview": "overview",
            "port": port_view(fulcrum),
            "hand": HAND_CAMERA,
        }

    def frame(self, state: State, lines: list[str]) -> Image8:
        """The frame of the scene posed from ``state``, with ``lines`` written on it."""
        self.poser.set(*state)
        data = self.poser.data
        if self.camera != "all":
            return overlay(self.renderer.rgb(data, self.views[self.camera]), lines)
        w, h = self.renderer.size
        grid = np.zeros((2 * h, 2 * w, 3), dtype=np.uint8)
        for i, name in enumerate(("overview", "port", "hand")):
            r, c = divmod(i, 2)
            tile = overlay(self.renderer.rgb(data, self.views[name]), [name])
            grid[r * h : (r + 1) * h, c * w : (c + 1) * w] = tile
        panel = overlay(np.zeros((h, w, 3), dtype=np.uint8), lines)
        grid[h:, w:] = panel
        out = np.zeros((self.size[1], self.size[0], 3), dtype=np.uint8)
        out[: 2 * h, : 2 * w] = grid
        return out

    def close(self) -> None:
        """Release the renderer."""
        self.renderer.close()


def render_video(
    run_dir: Path | str,
    *,
    camera: Camera = "overview",
    fps: float = 30.0,
    size: tuple[int, int] = (640, 360),
    out: Path | str | None = None,
) -> VideoResult:
    """Render a run directory's log as an MP4 (see the module docstring).

    Args:
        run_dir: The run directory.
        camera: ``overview``, ``port`` (close-up of the trocar point), ``hand`` (the palm
            camera) or ``all``.
        fps: Frames per second of simulated time (1-240).
        size: Frame (width, height) [px], even.
        out: The MP4 file; default ``run_dir/video.mp4``.

    Returns:
        What was written.

    Raises:
        TrocarError: Bad arguments, a directory with no time series, or no renderer.
    """
    check_options(fps, size)
    run_dir = Path(run_dir)
    path = run_dir / VIDEO if out is None else Path(out)
    log = load_replay(run_dir)
    source = FrameSource(log.fulcrum, camera, size)
    start, cpu = time.perf_counter(), _cpu()
    times = frame_times(log, fps)
    tmp = path.with_name(path.name + ".part.mp4")
    writer = encoder(tmp, size, fps)
    try:
        for t in times:
            k = log.row_at(float(t))
            writer.send(np.ascontiguousarray(source.frame(log.state(k), caption(log, k))))
    finally:
        writer.close()
        source.close()
    tmp.replace(path)
    wall = time.perf_counter() - start
    return VideoResult(path, len(times), fps, size, wall, _cpu() - cpu)


def check_options(fps: float, size: tuple[int, int]) -> None:
    """Raise a :class:`TrocarError` naming ``--fps`` or ``--size`` when out of range."""
    if not (1.0 <= fps <= 240.0):
        raise TrocarError(f"--fps must be 1-240 frames per second; got {fps}")
    if size[0] % 2 or size[1] % 2:
        raise TrocarError(f"--size must be even (H.264 in yuv420p); got {size[0]}x{size[1]}")


def encoder(path: Path, size: tuple[int, int], fps: float) -> Generator[None, Image8 | None, None]:
    """The started H.264 encoder writing ``path``: send it RGB frames (H, W, 3), then close it."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(path), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p", quality=6,
        macro_block_size=2, ffmpeg_log_level="error",
        output_params=["-threads", "1", "-preset", PRESET],
    )  # fmt: skip
    writer.send(None)
    return writer  # type: ignore[no-any-return]


def _cpu() -> float:
    """CPU time of this process and of its finished children (the encoder) [s]."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


__all__ = [
    "CAMERAS",
    "VIDEO",
    "Camera",
    "FrameSource",
    "State",
    "VideoResult",
    "caption",
    "caption_of",
    "check_options",
    "encoder",
    "frame_times",
    "overlay",
    "parse_size",
    "port_view",
    "render_video",
]
