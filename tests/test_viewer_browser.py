"""trocar view in headless Chromium: the page draws the robot, the timeline moves it, and software
WebGL draws it without antialiasing."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from browser import Page, canvas, chromium, colour_mask, wait_for
from replay_run import GeomTruth, replay_run  # noqa: F401 (a fixture)
from trocar.sim.posing import body_meshes
from trocar.viewer.replay_viewer import ReplayViewer

#: Whether the page found software WebGL, and whether its 3-D canvas is antialiased.
ANTIALIAS = (
    "[window.__trocarSoftwareWebGL, [...document.querySelectorAll('canvas')].sort((a, b) => "
    "b.width * b.height - a.width * a.height)[0].getContext('webgl2').getContextAttributes()"
    ".antialias]"
)


def robot_colour(viewer: ReplayViewer) -> tuple[float, float, float]:
    """The colour of the iiwa's first link in the model (its orange)."""
    shape = next(s for s in body_meshes(viewer.poser.model) if s.body == "iiwa_link_1")
    r, g, b = (float(c) for c in shape.rgba[:3])
    return r, g, b


@pytest.fixture(scope="module")
def viewer(replay_run: tuple[Path, GeomTruth]) -> Iterator[ReplayViewer]:  # noqa: F811
    chromium()
    v = ReplayViewer(replay_run[0], port=0)
    yield v
    v.close()


def test_the_page_draws_the_robot_and_the_timeline_moves_it(viewer: ReplayViewer) -> None:
    orange = robot_colour(viewer)

    def robot(image: np.ndarray) -> np.ndarray:
        return colour_mask(canvas(image), orange)

    with Page() as page:
        page.open(viewer.url)
        first, _ = wait_for(page, lambda image: robot(image).mean() > 0.003)
        assert robot(first).mean() > 0.003  # the arm's orange over a real share of the canvas
        assert canvas(first).std() > 20.0  # a scene, not a blank page
        still = robot(page.screenshot())
        assert (still ^ robot(first)).mean() < 1e-3  # nothing moves without the timeline
        viewer.seek(viewer.log.duration)
        after = robot(page.screenshot())
        if (after ^ robot(first)).mean() < 2e-3:  # the frame may not have been drawn yet
            after = robot(wait_for(page, lambda i: (robot(i) ^ robot(first)).mean() > 2e-3)[0])
        assert (after ^ robot(first)).mean() > 2e-3
        shift = np.argwhere(after).mean(axis=0) - np.argwhere(robot(first)).mean(axis=0)
        assert np.linalg.norm(shift) > 3.0  # the arm's pixels moved [px]
        # SwiftShader is a software renderer: the page turned the canvas's antialiasing off.
        assert page.evaluate(ANTIALIAS) == [True, False]
        page.open(viewer.url + "?antialias=1")  # kept on when asked for
        wait_for(page, lambda image: robot(image).mean() > 0.003)
        assert page.evaluate(ANTIALIAS) == [True, True]
