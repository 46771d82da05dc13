"""The report's section on seeing the run: the embedded video, when there is one, and the viewer.

``trocar video RUN_DIR`` (or ``trocar run --video``) writes :data:`VIDEO` into the run directory;
the report embeds it with a relative link and says how to open the 3-D viewer of the run.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The video of a run directory.
VIDEO = "video.mp4"
#: The run directory's report (as :data:`trocar.results.report.REPORT`).
_REPORT = "report.html"


def video_section(run_dir: Path, *, has_video: bool | None = None) -> str:
    """The HTML of the section: the video of ``run_dir`` if it exists, and the viewer command.

    ``has_video`` (when not None) says whether to embed the video instead of looking for it.
    """
    if (run_dir / VIDEO).is_file() if has_video is None else has_video:
        shown = (
            f'<video controls preload="metadata" style="max-width:100%" src="{VIDEO}">'
            f'<a href="{VIDEO}">{VIDEO}</a></video>'
        )
    else:
        shown = (
            "<p>No video yet: <code>trocar video RUN_DIR</code> renders one from the log "
            f"({VIDEO}; <code>trocar run --video</code> writes it with the run).</p>"
        )
    return (
        f"<h2>See the run</h2>\n{shown}\n<p>Replay it in 3-D: <code>trocar view RUN_DIR</code> "
        "starts a viewer on this computer (127.0.0.1) and prints its address; open it in a "
        "browser (timeline, play and pause, speed, a jump to each phase, camera presets). "
        "Ctrl-C stops it.</p>\n"
    )


def embed_video(run_dir: Path) -> bool:
    """Put the video into the run's written report in place of its no-video section (True: done).

    The rest of the report stays as written (its figures are not drawn again: that took about
    5 s of CPU after the run). False when there is no video, no report, or the report has no
    no-video section (written by another version: rewrite the whole report then).
    """
    run_dir = Path(run_dir)
    report = run_dir / _REPORT
    if not (run_dir / VIDEO).is_file() or not report.is_file():
        return False
    html = report.read_text(encoding="utf-8")
    old, new = video_section(run_dir, has_video=False), video_section(run_dir, has_video=True)
    if html.count(new) == 1:
        return True  # embedded already
    if html.count(old) != 1:
        return False
    partial = report.with_name(_REPORT + ".partial")
    partial.write_text(html.replace(old, new), encoding="utf-8")
    os.replace(partial, report)
    return True


__all__ = ["VIDEO", "embed_video", "video_section"]
