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
  callbacks over 5 s; in software WebGL each frame is drawn on the CPU);
- what limits it, over the same 5 s: ``webgl_frames_per_s``, the frames the 3-D canvas drew
  (its ``clear`` calls: the viewer draws on demand, at most one frame per callback);
  ``chromium_cpu_cores``, the CPU of Chromium's processes by type (``gpu-process`` runs
  SwiftShader, ``renderer`` the page's script and layout) in cores; and
  ``gpu_cpu_ms_per_webgl_frame``, the GPU process's CPU per frame drawn;
- ``canvas_px``: the size of the 3-D canvas's drawing buffer (viser lowers its pixel ratio to
  0.75 when frames come slowly; ``--fixed-dpr 1`` holds it at 1, for comparisons);
- ``software_webgl`` and ``antialias``: whether the page found a software WebGL renderer and
  whether the canvas is antialiased (off in software, see :mod:`trocar.viewer.page`;
  ``--antialias`` keeps it on, for comparisons).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from browser import Page, canvas, colour_mask
from trocar.sim.posing import body_meshes
from trocar.viewer.replay_viewer import ReplayViewer, set_value
from trocar.viewer.scene import ViewState

RAF = (
    "new Promise(done => { let n = 0; const d0 = window.__webglFrames; "
    "const t0 = performance.now(); const f = () => { n++; "
    "if (performance.now() - t0 < 5000) requestAnimationFrame(f); "
    "else { const s = (performance.now() - t0) / 1000; "
    "done([n / s, (window.__webglFrames - d0) / s]); } }; requestAnimationFrame(f); })"
)
#: Whether the page found software WebGL, and whether the 3-D canvas is antialiased.
ANTIALIAS = (
    "[window.__trocarSoftwareWebGL ?? null, [...document.querySelectorAll('canvas')]"
    ".sort((a, b) => b.width * b.height - a.width * a.height)[0]"
    ".getContext('webgl2').getContextAttributes().antialias]"
)
#: Counts the canvas's clears (one per frame drawn), installed before the page loads.
COUNT_FRAMES = """
window.__webglFrames = 0;
for (const C of [WebGL2RenderingContext, WebGLRenderingContext]) {
  const clear = C.prototype.clear;
  C.prototype.clear = function (...a) { window.__webglFrames++; return clear.apply(this, a); };
}
"""


def main() -> None:
    """Run the measurements (see the module docstring)."""
    parser = argparse.ArgumentParser()
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--play-s", type=float, default=10.0)
    parser.add_argument("--fixed-dpr", type=float, default=None)
    parser.add_argument("--antialias", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    viewer = ReplayViewer(args.run_dir, port=0)
    build = time.perf_counter() - start
    arm = next(s for s in body_meshes(viewer.poser.model) if s.body == "iiwa_link_1")
    orange = (float(arm.rgba[0]), float(arm.rgba[1]), float(arm.rgba[2]))
    out: dict[str, object] = {"run_dir": str(args.run_dir), "build_s": build}
    try:
        with Page() as page:
            page.call("Page.enable")
            page.call("Page.addScriptToEvaluateOnNewDocument", source=COUNT_FRAMES)
            params = [] if args.fixed_dpr is None else [f"fixedDpr={args.fixed_dpr}"]
            query = "?" + "&".join(params + (["antialias=1"] if args.antialias else []))
            opened = time.monotonic()
            page.open(viewer.url + query)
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
            before = _chromium_cpu(page)
            raf, drawn_gl, seconds = _client_rate(page, viewer)
            cores = {k: (v - before.get(k, 0.0)) / seconds for k, v in _chromium_cpu(page).items()}
            out["client_frames_per_s"] = raf
            out["webgl_frames_per_s"] = drawn_gl
            out["chromium_cpu_cores"] = {k: round(v, 3) for k, v in sorted(cores.items())}
            out["gpu_cpu_ms_per_webgl_frame"] = 1e3 * cores.get("gpu-process", 0.0) / drawn_gl
            out["canvas_px"] = page.evaluate(
                "[...document.querySelectorAll('canvas')].map(c => [c.width, c.height])"
                ".sort((a, b) => b[0] * b[1] - a[0] * a[1])[0]"
            )
            out["software_webgl"], out["antialias"] = page.evaluate(ANTIALIAS)
            viewer.serve(max(0.0, args.play_s - (time.perf_counter() - wall)))
            elapsed = time.perf_counter() - wall
            out["server_frames_per_s"] = drawn[0] / elapsed
            out["server_cpu_ms_per_frame"] = 1e3 * (time.process_time() - cpu) / max(drawn[0], 1)
    finally:
        viewer.close()
    print(json.dumps(out, indent=2))


def _client_rate(page: Page, viewer: ReplayViewer) -> tuple[float, float, float]:
    """Chromium's and the canvas's frame rates over 5 s, and the wall seconds they took.

    The playback goes on meanwhile, in a thread.
    """
    import threading

    player = threading.Thread(target=viewer.serve, args=(5.5,), daemon=True)
    player.start()
    start = time.perf_counter()
    try:
        reply = page.call("Runtime.evaluate", expression=RAF, awaitPromise=True, returnByValue=True)
        raf, gl = reply["result"]["value"]  # type: ignore[index]
        return float(raf), float(gl), time.perf_counter() - start
    finally:
        player.join()


def _chromium_cpu(page: Page) -> dict[str, float]:
    """CPU seconds so far of the browser's processes, by their ``--type`` (Linux /proc)."""
    root = page.pid
    parents: dict[int, int] = {}
    kinds: dict[int, tuple[str, float]] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            # Chromium rewrites its command line: one string of space-separated words.
            words = Path(f"/proc/{entry}/cmdline").read_text().replace("\0", " ").split()
        except OSError:
            continue
        pid = int(entry)
        parents[pid] = int(stat[1])
        kind = next((w.split("=", 1)[1] for w in words if w.startswith("--type=")), "browser")
        kinds[pid] = (kind, (int(stat[11]) + int(stat[12])) / tick)
    out: dict[str, float] = {}
    for pid, (kind, cpu) in kinds.items():
        p = pid
        while p != root and p in parents and p > 1:
            p = parents[p]
        if p == root:
            out[kind] = out.get(kind, 0.0) + cpu
    return out


if __name__ == "__main__":
    main()
