"""Sub-pixel centre line of an anti-aliased, shaded strip against its exact position."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.perception.subpixel import edge_centre_points

BACKGROUND = np.array([235.0, 205.0, 165.0])  # the table's beige
SHAFT = np.array([25.0, 60.0, 230.0])  # the instruments' blue, lit


def strip_image(
    angle_deg: float, offset: float, width: float, shading: float, size: int = 96
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An RGB image of a strip through the image centre, box-filtered (8 x 8 samples a pixel).

    The strip's colour darkens toward its sides (a cylinder lit from one side): ``shading`` is
    the fraction lost at the sides (more on the left side). Returns the image, the line's point
    and its unit direction.
    """
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    n = np.array([-d[1], d[0]])
    point = np.array([size / 2 - 0.5, size / 2 - 0.5]) + offset * n
    s = (np.arange(8) + 0.5) / 8 - 0.5
    ys, xs = np.mgrid[0:size, 0:size].astype(float)
    sx = xs[..., None, None] + s[None, None, None, :]
    sy = ys[..., None, None] + s[None, None, :, None]
    across = (sx - point[0]) * n[0] + (sy - point[1]) * n[1]
    u = np.clip(across / (width / 2), -1.0, 1.0)
    inside = np.abs(across) <= width / 2
    light = 1.0 - shading * np.where(u < 0, u**2, 0.6 * u**2)
    colour = inside[..., None] * (light[..., None] * SHAFT) + (~inside[..., None]) * BACKGROUND
    image = np.clip(np.round(colour.mean(axis=(2, 3))), 0, 255).astype(np.uint8)
    return image, point, d


@pytest.mark.parametrize("angle_deg", [63.0, 78.0, 101.0, 20.0])
@pytest.mark.parametrize("shading", [0.0, 0.5])
def test_the_centre_points_lie_on_the_strips_axis(angle_deg: float, shading: float) -> None:
    image, point, d = strip_image(angle_deg, offset=0.3, width=9.0, shading=shading)
    n = np.array([-d[1], d[0]])
    grid = np.argwhere(np.ones(image.shape[:2], dtype=bool))[:, ::-1]
    pixels = grid[np.abs((grid - point) @ n) <= 4.0].astype(np.int64)  # the strip's mask
    found = edge_centre_points(image, pixels, d)
    assert len(found) > 60
    offsets = (found - point) @ n
    # Each point within 0.1 px of the axis, their mean (the line fit's) within 0.03 px.
    assert np.abs(offsets).max() < 0.1
    assert abs(offsets.mean()) < 0.03


@pytest.mark.parametrize("side", [-3, 3])
def test_rows_beside_another_object_are_not_read(side: int) -> None:
    """Another object's edge where a row's background is read: that row gives no centre point.

    A slanted strip; in the rows below the middle, the pixel three columns outside its mask's run
    on one side is painted the strip's blue (a neighbour's edge). Coverage against that colour
    would be wrong, so those rows are dropped; the other rows keep their points, on the axis.
    """
    image, point, d = strip_image(80.0, offset=0.3, width=9.0, shading=0.5)
    n = np.array([-d[1], d[0]])
    grid = np.argwhere(np.ones(image.shape[:2], dtype=bool))[:, ::-1]
    pixels = grid[np.abs((grid - point) @ n) <= 4.0].astype(np.int64)
    clean = edge_centre_points(image, pixels, d)
    painted = image.copy()
    middle = image.shape[0] // 2
    for row in range(middle, image.shape[0]):
        xs = pixels[pixels[:, 1] == row, 0]
        if len(xs):
            x = xs.min() + side if side < 0 else xs.max() + side
            if 0 <= x < image.shape[1]:
                painted[row, x] = SHAFT.astype(np.uint8)
    found = edge_centre_points(painted, pixels, d)
    assert len(clean) > 60
    assert np.all(found[:, 1] < middle)
    kept = clean[clean[:, 1] < middle]
    np.testing.assert_allclose(found, kept[np.isin(kept[:, 1], found[:, 1])], atol=1e-9)
    # The points end at the cut, which is trimmed like an end of the strip (a run and 2 px).
    assert len(found) >= len(kept) - 12
    assert np.abs((found - point) @ n).max() < 0.1
