"""Measure the web viewer of a run directory in headless Chromium; prints JSON.

    MUJOCO_GL=egl PYTHONPATH=src python tools/bench_viewer.py RUN_DIR [--play-s 10]

- ``build_s``: reading the log and building the scene and the GUI, before the URL is printed;
- ``first_paint_s``: from opening the URL in Chromium (SwiftShader WebGL, the flags of
  tests/browser.py) to the first screenshot whose 3-D canvas shows the arm's orange over at
  least 0.1 % of it;
- ``server_frames_per_s``: playback at 1x for ``--play-s`` wall seconds with the page open: the
  scene poses the server sent per wall second (its goal rate is the viewer's ``FRAME_RATE``),
  and ``server_cpu_ms_per_frame`` the CPU of the process (all threads) per frame;
- ``client_frames_per_s``: frames Chromium drew per second meanwhile (``requestAnimationFrame``
  callbacks over 5 s; in software WebGL each frame is drawn on the CPU).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from browser import Page, canvas, colour_mask
from trocar.sim.posing import body_meshes
from trocar.viewer.replay_viewer import ReplayViewer, set_value
from trocar.viewer.scene import ViewState

RAF = (
    "new Promise(done => { let n = 0; const t0 = performance.now(); const f = () => { n++; "
    "if (performance.now() - t0 < 5000) requestAnimationFrame(f); "
    "else done(n / ((performance.now() - t0) / 1000)); }; requestAnimationFrame(f); })"
)


def main() -> None:
    """Run the measurements (see the module docstring)."""
    parser = argparse.ArgumentParser()
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--play-s", type=float, default=10.0)
    args = parser.parse_args()
    start = time.perf_counter()
    viewer = ReplayViewer(args.run_dir, port=0)
    build = time.perf_counter() - start
    arm = next(s for s in body_meshes(viewer.poser.model) if s.body == "iiwa_link_1")
    orange = (float(arm.rgba[0]), float(arm.rgba[1]), float(arm.rgba[2]))
    out: dict[str, object] = {"run_dir": str(args.run_dir), "build_s": build}
    try:
        with Page() as page:
            opened = time.monotonic()
            page.open(viewer.url)
            while colour_mask(canvas(page.screenshot()), orange).mean() < 0.001:
                if time.monotonic() - opened > 120.0:
                    raise SystemExit("no robot on the page in 120 s")
            out["first_paint_s"] = time.monotonic() - opened
            set_value(viewer.playing, True)
            drawn = [0]
            show = viewer.view.show

            def counted(state: ViewState) -> None:
                drawn[0] += 1
                show(state)

            viewer.view.show = counted  # type: ignore[method-assign]
            cpu, wall = time.process_time(), time.perf_counter()
            viewer.serve(1.0)
            out["client_frames_per_s"] = _client_rate(page, viewer)
            viewer.serve(max(0.0, args.play_s - (time.perf_counter() - wall)))
            elapsed = time.perf_counter() - wall
            out["server_frames_per_s"] = drawn[0] / elapsed
            out["server_cpu_ms_per_frame"] = 1e3 * (time.process_time() - cpu) / max(drawn[0], 1)
    finally:
        viewer.close()
    print(json.dumps(out, indent=2))


def _client_rate(page: Page, viewer: ReplayViewer) -> float:
    """Chromium's frame rate over 5 s while the playback goes on (in a thread meanwhile)."""
    import threading

    player = threading.Thread(target=viewer.serve, args=(5.5,), daemon=True)
    player.start()
    try:
        reply = page.call("Runtime.evaluate", expression=RAF, awaitPromise=True)
        return float(reply["result"]["value"])  # type: ignore[index]
    finally:
        player.join()


if __name__ == "__main__":
    main()
