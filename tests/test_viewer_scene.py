"""What the viewer draws, without a browser: simplified paths and their tubes, the floor cut, the
shaft's pose, the served page."""

from __future__ import annotations

import urllib.request

import numpy as np
import pytest

from trocar.geometry.so3 import matrix_from_quaternion
from trocar.sim.posing import FLOOR_MARGIN, VISIBLE_GROUPS, ScenePoser, body_meshes, fit_planes
from trocar.viewer.page import SCRIPT, page_html, stock_page
from trocar.viewer.polyline import polyline, simplified, tube
from trocar.viewer.replay_viewer import HOST, start_server
from trocar.viewer.scene import z_to


def distance_to_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest of the segments (m, 2, 3), by brute force."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    ap = points[:, None, :] - a[None]
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.asarray(np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1))


def helix(n: int) -> np.ndarray:
    """A helix of 0.1 m radius, two turns, with a straight run after it (n + 200 points)."""
    s = np.linspace(0.0, 4.0 * np.pi, n)
    turns = np.stack([0.1 * np.cos(s), 0.1 * np.sin(s), 0.02 * s], axis=1)
    line = turns[-1] + np.linspace(0.0, 0.3, 201)[1:, None] * np.array([0.0, 0.6, 0.8])
    return np.vstack([turns, line])


@pytest.mark.parametrize("tolerance", [1e-5, 5e-5, 1e-3])
def test_every_point_stays_within_the_tolerance_of_the_simplified_path(tolerance: float) -> None:
    points = helix(20_000)
    segments = polyline(points, tolerance=tolerance)
    assert distance_to_segments(points, segments).max() <= tolerance * (1 + 1e-9)
    np.testing.assert_array_equal(segments[0, 0], points[0])
    np.testing.assert_array_equal(segments[-1, 1], points[-1])
    np.testing.assert_array_equal(segments[1:, 0], segments[:-1, 1])  # one connected path
    # A chord of a circle of radius r over angle a strays r (1 - cos(a / 2)) from the arc: the
    # helix needs about 4 pi / (2 acos(1 - tol / r)) chords (its rise bends it a little more).
    chords = 4.0 * np.pi / (2.0 * np.arccos(1.0 - tolerance / 0.1))
    assert 0.5 * chords < len(segments) < 2.5 * chords + 2
    # The straight run after the helix needs no point in between.
    assert len(simplified(points[-200:], tolerance)) == 2


def test_no_tolerance_keeps_every_finite_point_and_nan_rows_are_skipped() -> None:
    points = helix(300)
    points[5] = np.nan
    segments = polyline(points, tolerance=0.0)
    assert len(segments) == len(points) - 2
    assert np.isfinite(segments).all()
    assert polyline(points[:1]).shape == (0, 2, 3)


@pytest.mark.parametrize("sides", [3, 4, 8])
def test_the_tube_surrounds_each_segment_at_its_radius(sides: int) -> None:
    segments = polyline(helix(2000), tolerance=1e-3)
    segments = np.concatenate([segments, [[[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]]]])  # one along z
    radius = 2e-3
    vertices, faces = tube(segments, radius, sides)
    m = len(segments)
    assert vertices.shape == (2 * sides * m, 3)
    assert faces.shape == (2 * sides * m, 3)
    ring = vertices.reshape(m, 2, sides, 3)
    a, b = segments[:, None, None, 0], segments[:, None, None, 1]
    d = (b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True)
    rel = ring - a
    along = (rel * d).sum(-1)
    # The first ring lies in the plane through the start, the second through the end, each
    # vertex at the radius from the segment's line, evenly spaced around it.
    np.testing.assert_allclose(along[:, 0], 0.0, atol=1e-12)
    length = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    np.testing.assert_allclose(along[:, 1], np.repeat(length[:, None], sides, 1), rtol=1e-12)
    off_axis = rel - along[..., None] * d
    np.testing.assert_allclose(np.linalg.norm(off_axis, axis=-1), radius, rtol=1e-9)
    gap = np.linalg.norm(off_axis - np.roll(off_axis, 1, axis=2), axis=-1)
    np.testing.assert_allclose(gap, 2.0 * radius * np.sin(np.pi / sides), rtol=1e-9)
    # Every triangle faces away from its segment's axis, with nonzero area.
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    seg = np.repeat(np.arange(m), 2 * sides)
    mid = tri.mean(axis=1) - segments[seg, 0]
    axis = (segments[seg, 1] - segments[seg, 0]) / np.linalg.norm(
        segments[seg, 1] - segments[seg, 0], axis=1, keepdims=True
    )
    outward = mid - (mid * axis).sum(1, keepdims=True) * axis
    assert ((normal * outward).sum(1) > 0.0).all()
    assert faces.min() == 0
    assert faces.max() == len(vertices) - 1


def test_a_tube_leaves_out_zero_length_segments_and_refuses_bad_sizes() -> None:
    segments = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    vertices, faces = tube(segments, 1e-3, 4)
    assert vertices.shape == (8, 3)
    assert faces.shape == (8, 3)
    for radius, sides in ((0.0, 4), (1e-3, 2)):
        with pytest.raises(ValueError, match="sides must be >= 3 and radius > 0"):
            tube(segments, radius, sides)


def test_the_served_page_is_visers_with_the_antialiasing_script_first() -> None:
    stock = stock_page().read_text(encoding="utf-8")
    page = page_html(stock)
    head = page.index("<head>") + len("<head>")
    assert page[head:].lstrip().startswith(SCRIPT)
    assert page.replace("\n" + SCRIPT, "", 1) == stock  # nothing else changed
    with pytest.raises(ValueError, match="no <head>"):
        page_html("<html><body></body></html>")
    server = start_server(0)
    try:
        with urllib.request.urlopen(f"http://{HOST}:{server.get_port()}/") as reply:
            served = reply.read().decode("utf-8")
    finally:
        server.stop()
    assert served == page


def test_the_floor_is_cut_to_the_scene_above_it_plus_the_margin() -> None:
    poser = ScenePoser()
    m, d = poser.model, poser.data
    floor = m.geom("floor").id
    assert m.geom_size[floor][0] == 0.0  # infinite in the model
    fit_planes(m, d)
    half = m.geom_size[floor][:2]
    centre = m.geom_pos[floor][:2]
    # Independently: the world vertices of every other visible shape, as the viewer draws them.
    corners = []
    for shape in body_meshes(m):
        if shape.body == "world" and len(shape.faces) == 2:
            continue  # the floor itself
        R = d.xmat[shape.body_id].reshape(3, 3)
        corners.append(shape.vertices @ R.T + d.xpos[shape.body_id])
    xy = np.vstack(corners)[:, :2]
    lo, hi = centre - half, centre + half
    assert (xy >= lo + FLOOR_MARGIN - 1e-6).all()
    assert (xy <= hi - FLOOR_MARGIN + 1e-6).all()
    # Tight: the shapes reach the margin on every side (bounding boxes of boxes are exact).
    np.testing.assert_allclose(xy.min(axis=0), lo + FLOOR_MARGIN, atol=0.02)
    np.testing.assert_allclose(xy.max(axis=0), hi - FLOOR_MARGIN, atol=0.02)
    assert int(m.geom_group[floor]) in VISIBLE_GROUPS
    assert (2 * half < 6.0).all()  # smaller than the 6 m x 6 m drawn before


@pytest.mark.parametrize(
    "axis", [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, -0.5, 0.2), (1e-9, 0, -1)]
)
def test_the_shaft_frame_turns_z_onto_the_axis(axis: tuple[float, float, float]) -> None:
    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    q = z_to(a)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(matrix_from_quaternion(q) @ [0.0, 0.0, 1.0], a, atol=1e-9)
