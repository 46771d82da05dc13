"""The commands that show a run: ``trocar video``, ``trocar view`` and ``trocar teleop``.

Each is a plain function registered on the app by :mod:`trocar.cli.app` (one line each). They
import the viewer package (the ``viewer`` extra: viser, imageio-ffmpeg) only when they run, and
turn what it raises into one line and an exit code: 2 for bad input (a directory that is not a
run, a bad option, the extra not installed), 130 for Ctrl-C.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from rich.text import Text

from trocar.cli import teleop_options as shaping
from trocar.cli.output import echo_json

if TYPE_CHECKING:
    from trocar.viewer.video import VideoResult

T = TypeVar("T")
EXIT_BAD_INPUT, EXIT_INTERRUPTED = 2, 130
#: What to install when the viewer's packages are missing.
EXTRA_HINT = "install the viewer extra: pip install 'trocar[viewer]'"

CameraOption = Annotated[
    str,
    typer.Option(
        help="View: overview (the room), port (close-up of the trocar point), hand (the palm "
        "camera) or all (the three tiled)."
    ),
]


def _fail(code: int, line: str) -> NoReturn:
    Console(stderr=True).print(Text(line, style="red"), soft_wrap=True, highlight=False)
    raise typer.Exit(code)


def guarded(call: Callable[[], T]) -> T:
    """Run ``call``; bad input and a missing extra exit 2 with one line, Ctrl-C exits 130."""
    from trocar.errors import TrocarError

    try:
        return call()
    except KeyboardInterrupt:
        _fail(EXIT_INTERRUPTED, "interrupted")
    except ModuleNotFoundError as error:
        _fail(EXIT_BAD_INPUT, f"error: {error.name} is not installed; {EXTRA_HINT}")
    except (TrocarError, OSError) as error:
        _fail(EXIT_BAD_INPUT, f"error: {error}")


def write_video(
    run_dir: Path, *, camera: str, fps: float, size: str, out: Path | None, quiet: bool = False
) -> VideoResult:
    """Render the video of ``run_dir`` and rewrite its report to embed it."""
    from trocar.results.report import write_report
    from trocar.results.report_video import VIDEO, embed_video
    from trocar.viewer.video import CAMERAS, parse_size, render_video

    if camera not in CAMERAS:
        raise typer.BadParameter(f"one of {', '.join(CAMERAS)}", param_hint="--camera")
    wh = guarded(lambda: parse_size(size))
    err = Console(stderr=True)
    if not quiet:
        err.print(f"rendering the video of {escape(str(run_dir))} ({camera}, {fps:g} fps, {size})")
    result = guarded(lambda: render_video(run_dir, camera=camera, fps=fps, size=wh, out=out))
    into_run = out is None or Path(out).resolve() == (Path(run_dir) / VIDEO).resolve()
    if into_run and not embed_video(Path(run_dir)):
        write_report(Path(run_dir))
    if not quiet:
        err.print(
            f"{result.frames} frames in {result.wall_s:.1f} s ({result.frames_per_s:.1f} frames/s;"
            f" {result.frames_per_cpu_s:.1f} per CPU second)"
        )
    return result


def video_recorder(inner: object) -> object:
    """A recorder that renders the run's video in a second process while the run goes."""

    def start() -> object:
        from trocar.viewer.recorder import VideoRecorder

        return VideoRecorder(inner=inner)

    return guarded(start)


def finish_video(recorder: object, run_dir: Path, *, quiet: bool = False) -> VideoResult:
    """Move the recorded video into ``run_dir`` and rewrite its report to embed it.

    A run that recorded nothing (no tick ran: the kinematic mode), or whose video process
    failed (the line says so), is rendered from its log.
    """
    from trocar.results.report import write_report
    from trocar.results.report_video import embed_video
    from trocar.viewer.recorder import VideoRecorder

    assert isinstance(recorder, VideoRecorder)
    result = guarded(lambda: recorder.finish(run_dir))
    if recorder.failed:
        Console(stderr=True).print(
            f"video: {recorder.failed}; rendering it from the log instead", highlight=False
        )
    if result is None:
        return write_video(
            run_dir, camera="overview", fps=30.0, size="640x360", out=None, quiet=quiet
        )
    if not embed_video(Path(run_dir)):
        write_report(Path(run_dir))
    if not quiet:
        import resource

        own = resource.getrusage(resource.RUSAGE_SELF)
        Console(stderr=True).print(
            f"video: {result.frames} frames drawn during the run by a second process "
            f"({result.cpu_s:.1f} s of its CPU; the run's own process "
            f"{own.ru_utime + own.ru_stime:.1f} s; the run waited {result.wait_s:.1f} s for "
            "the last frames)"
        )
    return result


def live_view(inner: object, port: int) -> object:
    """A live view of a run on ``127.0.0.1:port`` that passes progress on to ``inner``."""

    def start() -> object:
        from trocar.viewer.live import LiveView

        live = LiveView(port=port, inner=inner)
        Console(stderr=True).print(f"live view: open {live.url}", soft_wrap=True)
        return live

    return guarded(start)


def video(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by trocar run.")],
    camera: CameraOption = "overview",
    fps: Annotated[
        float, typer.Option(min=1.0, max=240.0, help="Frames per second of simulated time.")
    ] = 30.0,
    size: Annotated[str, typer.Option(help="Frame size WxH in pixels (even).")] = "640x360",
    out: Annotated[
        Path | None, typer.Option(help="The MP4 file. Default: RUN_DIR/video.mp4.")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress on stderr.")] = False,
    as_json: Annotated[
        bool,
        typer.Option("--json", help="Print the file, frames, wall and CPU time as JSON."),
    ] = False,
) -> None:
    """Render an H.264 MP4 of a run from its log (MuJoCo's offscreen renderer).

    One frame per 1/fps of simulated time, with the time, the phase and the RCM error written on
    it. The report of the run directory embeds RUN_DIR/video.mp4 once it exists.
    """
    result = write_video(run_dir, camera=camera, fps=fps, size=size, out=out, quiet=quiet)
    if as_json:
        echo_json(result.as_dict())
    else:
        typer.echo(str(result.path))


def view(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by trocar run.")],
    port: Annotated[
        int, typer.Option(min=0, max=65535, help="TCP port on 127.0.0.1 (0: any free port).")
    ] = 8080,
) -> None:
    """Replay a run in the browser: a 3-D viewer on this computer only (127.0.0.1).

    Prints the address to open. The scene is the model's (arm, hand, instruments, table, phantom)
    posed from the run's log, with the trocar point, the shaft, the planned (blue) and actual (red)
    tip paths and the wall-force arrow; the panel has a timeline, play and pause, the speed
    (0.1x-10x), a jump to each phase, readouts and camera presets. Ctrl-C stops it.
    """

    def start() -> None:
        from trocar.viewer.replay_viewer import ReplayViewer

        viewer = ReplayViewer(run_dir, port=port)
        typer.echo(f"trocar view: open {viewer.url} (Ctrl-C stops)")
        viewer.serve_forever()

    guarded(start)


def teleop(
    scenario: Annotated[
        str, typer.Argument(help="Scenario TOML file, or the name of a shipped scenario.")
    ] = "rp3b",
    port: Annotated[
        int, typer.Option(min=0, max=65535, help="TCP port on 127.0.0.1 (0: any free port).")
    ] = 8080,
    out: Annotated[
        Path | None, typer.Option(help="Run directory of the session (new or empty).")
    ] = None,
    scale: Annotated[
        float, typer.Option(min=1e-3, max=10.0, help="Tip motion per master motion (1:3).")
    ] = 1.0 / 3.0,
    tremor_hz: shaping.TremorHz = shaping.TREMOR_HZ,
    max_acceleration: shaping.MaxAcceleration = shaping.MAX_ACCELERATION,
    max_jerk: shaping.MaxJerk = shaping.MAX_JERK,
) -> None:
    """Steer the instrument tip yourself, in physics, from the browser (127.0.0.1).

    The arm first picks the instrument and inserts it through the port (automatic, about a
    minute here); then the address to open is printed. Drag the handle (or press the buttons) to
    move the tip: scaled, within the body's limits, tremor-filtered, jerk-limited, the shaft
    pivoting about the trocar point under the RCM loop (``--tremor-hz 8 --max-acceleration 0.1
    --max-jerk 10``: about 50 ms from a press to 0.1 mm of tip motion, against 130 ms). The
    clutch lets the handle move alone. "retract and finish" (or Ctrl-C) pulls the instrument out
    and writes the session's run directory, which trocar view replays.
    """

    def start() -> Path:
        from trocar.scenario import load_scenario, resolve_scenario
        from trocar.teleop import TeleopOptions, TeleopSession
        from trocar.viewer.teleop_page import TeleopPage

        err = Console(stderr=True)
        spec = load_scenario(resolve_scenario(scenario))
        options = TeleopOptions(
            scale=scale,
            tremor_hz=tremor_hz,
            max_acceleration=max_acceleration,
            max_jerk=max_jerk,
        )
        session = TeleopSession(spec, options=options)
        err.print(f"{spec.name}: automatic pick, transport and insertion in physics")
        if not session.start():
            failed = next(o for o in session.outcomes if o.status != "success")
            _fail(1, f"{failed.name} {failed.status}: {failed.reason}")
        page = TeleopPage(session, port=port)
        typer.echo(f"trocar teleop: open {page.url} (retract and finish, or Ctrl-C, to end)")
        return page.serve(out)

    run_dir = guarded(start)
    typer.echo(f"run directory: {run_dir} (replay: trocar view {run_dir})")


__all__ = [
    "finish_video",
    "guarded",
    "live_view",
    "teleop",
    "video",
    "video_recorder",
    "view",
    "write_video",
]
