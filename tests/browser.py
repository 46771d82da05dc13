"""A headless Chromium page driven over the DevTools protocol (Debian's ``chromium``, SwiftShader).

:func:`chromium` finds the browser or skips the test saying how to get it. :class:`Page` starts
the browser with the flags of shared/STACK-NOTES.md in a fresh profile, opens a URL and takes
screenshots whenever asked (the WebGL scene takes seconds to build in software: the tests poll
until what they look for is drawn, with a deadline). Colours are compared by chromaticity, which
shading does not change.
"""

from __future__ import annotations

import base64
import contextlib
import io
import itertools
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from types import TracebackType

import numpy as np
import pytest
from PIL import Image
from websockets.sync.client import connect

SIZE = (1280, 720)
#: The part of the page the 3-D canvas shows unobstructed (left of the GUI panel, below the
#: software-rendering notice): x from, x to, y from, y to [px].
CANVAS = (320, 940, 160, 720)


def chromium() -> str:
    """The Chromium executable; skips the test (saying how to get it) when there is none."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no headless browser: install Debian's chromium (apt-get install -y chromium)")


class Page:
    """One browser tab (see the module docstring); use as a context manager."""

    def __init__(self) -> None:
        self._profile = tempfile.mkdtemp(prefix="trocar-chromium-")
        flags = [
            "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--no-first-run",
            f"--user-data-dir={self._profile}", "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader", f"--window-size={SIZE[0]},{SIZE[1]}",
            "--remote-debugging-port=0", "about:blank",
        ]  # fmt: skip
        self._browser = subprocess.Popen(  # its own process group: close stops its helpers too
            [chromium(), *flags],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        port_file = Path(self._profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 60.0
        while not port_file.is_file() or not port_file.read_text().strip():
            if time.monotonic() > deadline or self._browser.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not start its DevTools server")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as reply:
            tab = next(t for t in json.load(reply) if t["type"] == "page")
        self._ws = connect(tab["webSocketDebuggerUrl"], max_size=2**26, open_timeout=30)
        self._ids = itertools.count(1)

    def call(self, method: str, **params: object) -> dict[str, object]:
        """Send a DevTools command and return its result."""
        key = next(self._ids)
        self._ws.send(json.dumps({"id": key, "method": method, "params": params}))
        while True:
            message = json.loads(self._ws.recv(timeout=120))
            if message.get("id") == key:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return dict(message.get("result", {}))

    @property
    def pid(self) -> int:
        """The browser's process id (its helpers are its descendants)."""
        return int(self._browser.pid)

    def open(self, url: str) -> None:
        """Navigate to ``url``."""
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str) -> object:
        """The value of a JavaScript expression in the page (JSON-serialisable values)."""
        reply = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        result = reply.get("result", {})
        return result.get("value") if isinstance(result, dict) else None

    def click_button(self, label: str, *, timeout_s: float = 90.0) -> None:
        """Click, with the mouse, the page's button labelled ``label`` once it is shown."""
        find = (
            "(() => { const b = [...document.querySelectorAll('button')].find("
            f"e => e.textContent.trim() === {json.dumps(label)}); if (!b) return null; "
            "const r = b.getBoundingClientRect(); "
            "return r.width > 0 ? [r.x + r.width / 2, r.y + r.height / 2] : null; })()"
        )
        deadline = time.monotonic() + timeout_s
        steady, where = 0, None
        while steady < 5:  # shown, and still for a second (the panel animates as it opens)
            if time.monotonic() > deadline:
                raise AssertionError(f"no button {label!r} on the page in {timeout_s} s")
            time.sleep(0.2)
            now = self.evaluate(find)
            steady = steady + 1 if isinstance(now, list) and now == where else 0
            where = now
        assert isinstance(where, list)
        x, y = (float(v) for v in where)
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    def screenshot(self) -> np.ndarray:
        """The page now, RGB (H, W, 3) uint8."""
        for attempt in range(50):  # just after a navigation the tab may not be attached yet
            try:
                data = self.call("Page.captureScreenshot", format="png")["data"]
                break
            except RuntimeError:
                if attempt == 49:
                    raise
                time.sleep(0.2)
        image = Image.open(io.BytesIO(base64.b64decode(str(data)))).convert("RGB")
        return np.asarray(image, dtype=np.uint8)

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        if getattr(self, "_ws", None) is not None:
            self._ws.close()
        self._browser.terminate()
        try:
            self._browser.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self._browser.kill()
        with contextlib.suppress(ProcessLookupError):  # helpers still writing into the profile
            os.killpg(self._browser.pid, signal.SIGKILL)
        for attempt in range(20):
            try:
                shutil.rmtree(self._profile)
                break
            except FileNotFoundError:
                break
            except OSError:  # a helper that was just killed may still be closing its files
                if attempt == 19:
                    raise
                time.sleep(0.1)

    def __enter__(self) -> Page:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def canvas(image: np.ndarray) -> np.ndarray:
    """The unobstructed part of the 3-D canvas (:data:`CANVAS`)."""
    x0, x1, y0, y1 = CANVAS
    return image[y0:y1, x0:x1]


def colour_mask(
    image: np.ndarray, rgb: tuple[float, float, float], tol: float = 0.04
) -> np.ndarray:
    """Pixels of ``rgb``'s chromaticity (r, g, b) / (r + g + b), within ``tol``.

    They must also be saturated like it: a faded, still-loading page is not counted.
    """
    px = image.astype(np.float64)
    total = px.sum(axis=2)
    chroma = px / np.maximum(total, 1.0)[..., None]
    target = np.asarray(rgb, dtype=np.float64) / sum(rgb)
    spread = px.max(axis=2) - px.min(axis=2)
    want = 255.0 * (max(rgb) - min(rgb))
    return (np.abs(chroma - target).max(axis=2) < tol) & (spread > 0.6 * want)


def wait_for(page: Page, ready: object, *, timeout_s: float = 90.0) -> tuple[np.ndarray, float]:
    """Screenshots until ``ready(image)`` is true; the image and the seconds it took."""
    start = time.monotonic()
    while True:
        image = page.screenshot()
        if ready(image):  # type: ignore[operator]
            return image, time.monotonic() - start
        if time.monotonic() - start > timeout_s:
            raise AssertionError(f"the page did not show what was waited for in {timeout_s} s")
        time.sleep(0.2)
