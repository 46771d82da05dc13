"""trocar video: an H.264 MP4 of a run's log that decodes, one frame per 1/fps, not blank."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest

from replay_run import TICKS, GeomTruth, replay_run, short_run  # noqa: F401 (a fixture)
from trocar.errors import TrocarError
from trocar.results.report import write_report
from trocar.results.report_video import embed_video
from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import SceneModel
from trocar.task.progress import ProgressMonitor
from trocar.task.run import true_fulcrum
from trocar.viewer.recorder import VideoRecorder
from trocar.viewer.replay import load_replay
from trocar.viewer.video import frame_times, parse_size, render_video


def decode(path: Path) -> tuple[dict[str, object], list[np.ndarray]]:
    """Decode every frame with the ffmpeg that imageio-ffmpeg ships (its codec and size too)."""
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    cmd = [exe, "-v", "info", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    done = subprocess.run(cmd, capture_output=True, check=True)
    stream = re.search(r"Video: (\w+).*?, (\d+)x(\d+)", done.stderr.decode())
    assert stream is not None
    w, h = int(stream.group(2)), int(stream.group(3))
    raw = np.frombuffer(done.stdout, np.uint8)
    assert raw.size % (w * h * 3) == 0
    frames = list(raw.reshape(-1, h, w, 3))
    return {"codec": stream.group(1), "size": (w, h)}, frames


@pytest.fixture(scope="module")
def run_dir(
    replay_run: tuple[Path, GeomTruth],  # noqa: F811
    tmp_path_factory: pytest.TempPathFactory,
) -> Path:
    copy = tmp_path_factory.mktemp("video") / "run"
    shutil.copytree(replay_run[0], copy)
    return copy


def test_the_video_has_one_frame_per_frame_period_of_simulated_time(run_dir: Path) -> None:
    result = render_video(run_dir, camera="overview", fps=30.0, size=(320, 180))
    assert result.path == run_dir / "video.mp4"
    duration = (TICKS - 1) * 1e-3
    expected = int(np.floor(duration * 30.0)) + 1
    assert result.frames == expected == 18
    meta, frames = decode(result.path)
    assert meta["size"] == (320, 180)
    assert "h264" in str(meta["codec"])
    assert len(frames) == expected


def test_frames_show_the_scene_and_the_arm_moves(run_dir: Path) -> None:
    path = render_video(run_dir, camera="overview", fps=30.0, size=(320, 180)).path
    _, frames = decode(path)
    for frame in frames:
        assert frame.std() > 20.0  # a scene, not a blank or single-colour image
        assert len(np.unique(frame.reshape(-1, 3) // 32, axis=0)) > 8
    body = (slice(40, None), slice(None))  # below the overlay band
    change = np.abs(frames[-1][body].astype(int) - frames[0][body].astype(int))
    assert (change.max(axis=2) > 40).mean() > 1e-3  # the arm moved between the first and last


def test_every_camera_renders_and_all_tiles_three_views(run_dir: Path, tmp_path: Path) -> None:
    sizes = {}
    for camera in ("port", "hand", "all"):
        out = tmp_path / f"{camera}.mp4"
        render_video(run_dir, camera=camera, fps=10.0, size=(320, 180), out=out)  # type: ignore[arg-type]
        _, frames = decode(out)
        assert len(frames) == 6
        assert frames[-1].std() > 10.0
        sizes[camera] = frames[-1].shape
    assert sizes["all"] == (180, 320, 3)


def test_frame_times_step_by_one_period_up_to_the_last_row(run_dir: Path) -> None:
    log = load_replay(run_dir)
    t = frame_times(log, 30.0)
    np.testing.assert_allclose(np.diff(t), 1.0 / 30.0, rtol=0, atol=1e-12)
    assert t[-1] <= log.t[-1] < t[-1] + 1.0 / 30.0


def test_the_report_embeds_the_video_once_there_is_one(run_dir: Path) -> None:
    render_video(run_dir, camera="overview", fps=5.0, size=(160, 90))
    html = write_report(run_dir).read_text()
    assert "<video controls" in html
    assert 'src="video.mp4"' in html
    assert "trocar view RUN_DIR" in html


def test_embedding_the_video_gives_the_report_a_full_rewrite_gives(
    run_dir: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "video.mp4").unlink(missing_ok=True)
    assert embed_video(copy) is False  # no video: nothing to embed
    before = write_report(copy).read_text()
    assert "No video yet" in before
    render_video(copy, camera="overview", fps=5.0, size=(160, 90))
    assert embed_video(copy) is True
    embedded = (copy / "report.html").read_text()
    assert '<video controls preload="metadata"' in embedded
    assert "No video yet" not in embedded
    assert embedded == write_report(copy).read_text()  # the same page, the figures not redrawn
    assert embed_video(copy) is True  # embedded already: left as it is
    assert (copy / "report.html").read_text() == embedded


def test_bad_sizes_and_rates_are_refused_with_the_option_named(run_dir: Path) -> None:
    assert parse_size("640x360") == (640, 360)
    for bad in ("640", "641x360", "axb", "8x8"):
        with pytest.raises(TrocarError, match="--size"):
            parse_size(bad)
    with pytest.raises(TrocarError, match="--fps"):
        render_video(run_dir, fps=0.5)
    with pytest.raises(TrocarError, match="--camera"):
        render_video(run_dir, camera="side")  # type: ignore[arg-type]


def test_the_video_recorded_while_a_run_goes_is_the_one_rendered_from_its_log(
    tmp_path: Path,
) -> None:
    fulcrum = true_fulcrum(SceneModel(), load_scenario(resolve_scenario("rp3b")))
    with VideoRecorder(size=(320, 180)) as recorder:
        recorder.prepare(name="short", mode="physics", rows=("home", "pivot"), fulcrum=fulcrum)
        short_run(tmp_path / "run", monitors=[ProgressMonitor(recorder)])
    recorded = recorder.finish(tmp_path / "run")
    assert recorded is not None
    assert recorded.path == tmp_path / "run" / "video.mp4"
    from_log = render_video(tmp_path / "run", size=(320, 180), out=tmp_path / "from_log.mp4")
    assert recorded.frames == from_log.frames == 18
    assert np.isfinite(recorded.wait_s)  # the run's wait for the last frames is measured
    assert recorded.wait_s >= 0.0
    assert np.isnan(from_log.wait_s)  # rendered from the log: no run waited
    _, live = decode(recorded.path)
    _, logged = decode(from_log.path)
    assert len(live) == len(logged) == 18
    for a, b in zip(live, logged, strict=True):  # the same poses and captions, frame by frame
        np.testing.assert_array_equal(a, b)


def test_a_video_process_that_fails_is_reported_and_leaves_no_broken_file(
    tmp_path: Path,
) -> None:
    fulcrum = true_fulcrum(SceneModel(), load_scenario(resolve_scenario("rp3b")))
    with pytest.raises(TrocarError, match="--camera"):
        VideoRecorder(camera="side")  # type: ignore[arg-type]
    recorder = VideoRecorder(size=(320, 180))
    recorder.camera = "side"  # type: ignore[assignment]  # the child cannot draw this view
    with recorder:
        recorder.prepare(name="short", mode="physics", rows=("home", "pivot"), fulcrum=fulcrum)
        short_run(tmp_path / "run", monitors=[ProgressMonitor(recorder)])
    assert "failed" in recorder.failed or "ended early" in recorder.failed
    assert recorder.finish(tmp_path / "run") is None  # the CLI renders it from the log then
    assert not (tmp_path / "run" / "video.mp4").exists()
    assert not recorder.part.parent.exists()


def test_a_run_that_raises_leaves_no_temporary_folder_of_its_video(tmp_path: Path) -> None:
    class RunError(RuntimeError):
        run_dir = tmp_path

    recorder = VideoRecorder(size=(320, 180))
    folder = recorder.part.parent
    assert folder.is_dir()

    def failing_run() -> None:
        with recorder:
            raise RunError("the run failed")

    with pytest.raises(RunError):
        failing_run()
    assert not folder.exists()
    assert not (tmp_path / "video.mp4").exists()  # nothing was recorded, nothing is moved


def test_the_json_of_trocar_video_is_strict_json(run_dir: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from trocar.cli.app import app

    out = tmp_path / "v.mp4"
    args = ["video", str(run_dir), "--json", "--size", "320x180", "--out", str(out), "--quiet"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout, parse_constant=lambda word: pytest.fail(f"{word} in JSON"))
    assert data["frames"] == 18
    assert data["path"] == str(out)
    assert data["wait_s"] is None  # not a run with --video: no wait
