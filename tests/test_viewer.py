"""trocar view without a browser: the scene follows the timeline; the server is on 127.0.0.1."""

from __future__ import annotations

import socket
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from replay_run import GeomTruth, replay_run  # noqa: F401 (a fixture)
from trocar.errors import TrocarError
from trocar.geometry.so3 import matrix_from_quaternion
from trocar.sim.posing import ScenePoser
from trocar.viewer.replay_viewer import FRAME_RATE, ReplayViewer, set_value, start_server
from trocar.viewer.scene import SHAFT_LENGTH


@pytest.fixture(scope="module")
def viewer(replay_run: tuple[Path, GeomTruth]) -> Iterator[ReplayViewer]:  # noqa: F811
    v = ReplayViewer(replay_run[0], port=0)
    yield v
    v.close()


def other_address() -> str | None:
    """An address of this machine that is not loopback, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.255.255.255", 1))
            address = str(s.getsockname()[0])
        except OSError:
            return None
    return None if address.startswith("127.") else address


def test_the_server_answers_on_loopback_only(viewer: ReplayViewer) -> None:
    port = viewer.server.get_port()
    assert viewer.server.get_host() == "127.0.0.1"
    assert viewer.url == f"http://127.0.0.1:{port}"
    with urllib.request.urlopen(viewer.url, timeout=10) as reply:
        assert reply.status == 200
        assert b"<html" in reply.read().lower()
    address = other_address()
    if address is None:
        pytest.skip("this machine has no address besides loopback to try")
    with socket.socket() as s:
        s.settimeout(3.0)
        assert s.connect_ex((address, port)) != 0  # refused: nothing listens there


def test_moving_the_timeline_poses_every_body_from_that_row(viewer: ReplayViewer) -> None:
    reference = ScenePoser()
    moved = 0.0
    for t in (0.1, 0.35, 0.59):
        viewer.seek(t)
        k = viewer.log.row_at(t)
        reference.set(*viewer.log.state(k))
        xpos, xquat = reference.body_poses()
        for body, frame in viewer.view.frames.items():
            np.testing.assert_allclose(frame.position, xpos[body], rtol=0, atol=1e-9)
            np.testing.assert_allclose(frame.wxyz, xquat[body], rtol=0, atol=1e-9)
        hand = reference.model.body("bh_palm").id
        moved = max(moved, float(np.linalg.norm(viewer.view.frames[hand].position - xpos[0])))
        assert f"{viewer.log.t[k]:.3f} s" in viewer.readout.content
    assert moved > 0.1


def test_play_advances_by_the_speed_per_frame_and_phases_jump(viewer: ReplayViewer) -> None:
    viewer.seek(0.0)
    set_value(viewer.speed, 2.0)
    set_value(viewer.playing, True)
    for _ in range(3):
        viewer.step()
    played = 3 * 2.0 / FRAME_RATE
    assert viewer.time == pytest.approx(played, abs=1e-3)
    k = viewer.log.row_at(viewer.time)  # the scene shows that row (the slider may lag)
    reference = ScenePoser()
    reference.set(*viewer.log.state(k))
    hand = reference.model.body("bh_palm").id
    np.testing.assert_allclose(
        viewer.view.frames[hand].position, reference.body_poses()[0][hand], rtol=0, atol=1e-9
    )
    set_value(viewer.playing, False)  # paused: the slider shows the time at once
    assert viewer.timeline.value == pytest.approx(played, abs=1e-3)
    viewer.step()
    assert viewer.time == pytest.approx(played, abs=1e-3)
    assert viewer.timeline.value == pytest.approx(played, abs=1e-3)
    viewer.seek(viewer.log.duration - 0.01)  # playing past the end stops at the end
    set_value(viewer.playing, True)
    viewer.step()
    assert not viewer.playing.value
    assert viewer.time == pytest.approx(viewer.timeline.max, abs=1e-9)
    assert viewer.timeline.value == pytest.approx(viewer.timeline.max, abs=1e-9)
    pivot = next(s for s in viewer.log.spans if s.name == "pivot")
    option = next(o for o in viewer.phase_jump.options if o.startswith("pivot"))
    set_value(viewer.phase_jump, option)
    assert viewer.timeline.value == pytest.approx(pivot.start_s, abs=1e-3)
    assert "pivot" in viewer.readout.content


def test_camera_presets_look_at_the_port_and_through_the_hand(viewer: ReplayViewer) -> None:
    position, look_at, _ = viewer.cameras.view("port")
    np.testing.assert_allclose(look_at, viewer.log.fulcrum)
    assert 0.3 < np.linalg.norm(position - look_at) < 1.5
    position, look_at, _ = viewer.cameras.view("hand")
    palm = viewer.poser.data.body("bh_palm").xpos
    assert np.linalg.norm(position - palm) < 0.15


def test_a_bad_port_is_refused() -> None:
    with pytest.raises(TrocarError, match="--port"):
        start_server(70000)


def test_the_shaft_line_is_posed_at_the_tip_along_the_logged_axis(viewer: ReplayViewer) -> None:
    viewer.seek(0.4)
    k = viewer.log.row_at(0.4)
    shaft = viewer.view.shaft
    assert shaft.visible
    np.testing.assert_allclose(shaft.position, viewer.log.tip[k], atol=1e-12)
    axis = viewer.log.axis[k] / np.linalg.norm(viewer.log.axis[k])
    R = matrix_from_quaternion(shaft.wxyz)
    # The line's ends (0, 0, -L) and (0, 0, 0) in the frame: from L behind the tip to the tip.
    np.testing.assert_allclose(
        R @ [0.0, 0.0, -SHAFT_LENGTH] + shaft.position,
        viewer.log.tip[k] - SHAFT_LENGTH * axis,
        atol=1e-9,
    )
