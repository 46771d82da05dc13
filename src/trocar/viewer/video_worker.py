"""The process that draws and encodes the frames of ``trocar run --video``: :func:`draw`.

It lives apart from :mod:`trocar.viewer.recorder` so that the child process imports only what
drawing needs: a spawned child imports the module of its target first, and the recorder's
imports (the tick loop, the run record, the RCM metrics) cost the child 0.4 s of CPU for
nothing.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt


def draw(queue: Any, fulcrum: npt.NDArray[np.float64], camera: str, size: tuple[int, int],
         fps: float, path: str) -> None:  # fmt: skip
    """Draw and encode the frames the queue sends until None.

    Each item is (time [s], phase, RCM error [m], arm joints, finger joints, instrument states).
    Mesa's software rasterizer gets no threads of its own (``LP_NUM_THREADS=0``, read when the
    first OpenGL context is made): the child keeps to one core and leaves the other to the run.
    """
    os.environ.setdefault("LP_NUM_THREADS", "0")
    from trocar.viewer.video import FrameSource, caption_of, encoder

    source = FrameSource(fulcrum, camera, size)  # type: ignore[arg-type]  # checked by the parent
    writer = encoder(Path(path), size, fps)
    try:
        while (item := queue.get()) is not None:
            t, phase, e, q, hand, inst = item
            frame = source.frame((q, hand, inst), caption_of(t, phase, e))
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()
        source.close()


__all__ = ["draw"]
