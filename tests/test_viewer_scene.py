"""What the viewer draws, without a browser: simplified paths, the floor cut, the shaft's pose."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.geometry.so3 import matrix_from_quaternion
from trocar.sim.posing import FLOOR_MARGIN, VISIBLE_GROUPS, ScenePoser, body_meshes, fit_planes
from trocar.viewer.polyline import polyline, simplified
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
