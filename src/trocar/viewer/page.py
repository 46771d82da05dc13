"""The web page the viewer serves: viser's client with one script of trocar's in front.

viser's client asks WebGL for a multisampled (antialiased) canvas. In software WebGL (no GPU:
Chromium's SwiftShader, Mesa's llvmpipe) multisampling is rasterized on the CPU: it cost about
25 ms of the GPU process's CPU per frame of the rp3b replay at 1280x577, a third of the frame
(see the README). :data:`SCRIPT` runs before the client: it probes the WebGL renderer's name
and, when it is a software rasterizer, makes the canvas's WebGL contexts non-antialiased; a
browser with a GPU keeps viser's antialiasing. ``?antialias=1`` in the address keeps it in
software too (for comparisons). ``window.__trocarSoftwareWebGL`` says what the probe found.

viser 1.1.1 serves its client from a fixed folder; :func:`viser_server` starts the server with
the page's folder instead (a copy of viser's single-file ``index.html`` with the script
inserted), the only change to what the browser gets.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
import warnings
from pathlib import Path

import viser
import viser.infra

#: Runs in the page before viser's client (see the module docstring).
SCRIPT = """<script>
(() => {
  const probe = document.createElement("canvas").getContext("webgl2");
  let name = "";
  if (probe) {
    const info = probe.getExtension("WEBGL_debug_renderer_info");
    name = info ? String(probe.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
    const lose = probe.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
  }
  const soft = /swiftshader|llvmpipe|softpipe|software/i.test(name);
  window.__trocarSoftwareWebGL = soft;
  if (!soft || new URLSearchParams(location.search).get("antialias") === "1") return;
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    if (type === "webgl2" || type === "webgl") {
      attributes = Object.assign({}, attributes || {}, { antialias: false });
    }
    return getContext.call(this, type, attributes);
  };
})();
</script>"""
#: Where the script goes in viser's page.
MARKER = "<head>"

_lock = threading.Lock()
_root: Path | None = None


def page_html(stock: str) -> str:
    """The page ``stock`` (viser's) with :data:`SCRIPT` first in its head.

    Raises:
        ValueError: The page has no ``<head>``.
    """
    at = stock.find(MARKER)
    if at < 0:
        raise ValueError(f"viser's client page has no {MARKER}: cannot add the viewer's script")
    at += len(MARKER)
    return stock[:at] + "\n" + SCRIPT + stock[at:]


def stock_page() -> Path:
    """The client page viser ships (its build is one self-contained ``index.html``)."""
    return Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"


def page_root() -> Path | None:
    """The folder of the page (made once per process), or None if viser's page cannot be read."""
    global _root
    with _lock:
        if _root is None:
            try:
                html = page_html(stock_page().read_text(encoding="utf-8"))
            except (OSError, ValueError) as error:
                warnings.warn(f"serving viser's page unchanged: {error}", stacklevel=2)
                return None
            root = Path(tempfile.mkdtemp(prefix="trocar-viewer-page-"))
            atexit.register(shutil.rmtree, root, True)
            (root / "index.html").write_text(html, encoding="utf-8")
            _root = root
        return _root


def viser_server(host: str, port: int) -> viser.ViserServer:
    """A viser server on ``host:port`` that serves :func:`page_root`'s page.

    Raises:
        OSError: The port cannot be bound.
    """
    root = page_root()
    if root is None:
        return viser.ViserServer(host=host, port=port, verbose=False)
    base = viser.infra.WebsockServer

    class PageServer(base):  # type: ignore[misc, valid-type]
        def __init__(self, *args: object, **kwargs: object) -> None:
            kwargs["http_server_root"] = root
            super().__init__(*args, **kwargs)

    with _lock:  # viser builds its server as infra.WebsockServer(...): swapped meanwhile
        viser.infra.WebsockServer = PageServer  # type: ignore[misc]
        try:
            return viser.ViserServer(host=host, port=port, verbose=False)
        finally:
            viser.infra.WebsockServer = base  # type: ignore[misc]


__all__ = ["SCRIPT", "page_html", "page_root", "viser_server"]
