"""The report's section on seeing the run: the embedded video, when there is one, and the viewer.

``trocar video RUN_DIR`` (or ``trocar run --video``) writes :data:`VIDEO` into the run directory;
the report embeds it with a relative link and says how to open the 3-D viewer of the run.
"""

from __future__ import annotations

from pathlib import Path

#: The video of a run directory.
VIDEO = "video.mp4"


def video_section(run_dir: Path) -> str:
    """The HTML of the section: the video of ``run_dir`` if it exists, and the viewer command."""
    if (run_dir / VIDEO).is_file():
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


__all__ = ["VIDEO", "video_section"]
