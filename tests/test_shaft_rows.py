"""The row index of trocar.perception.shaft_line finds exactly the pixels the full test finds."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.perception.blobs import pixels_of
from trocar.perception.shaft_line import RowIndex, _within, fit_shaft, widen


def _pixels(seed: int) -> np.ndarray:
    mask = np.random.default_rng(seed).random((120, 160)) < 0.3
    return pixels_of(mask)


@pytest.mark.parametrize("seed", range(6))
def test_within_by_rows_equals_the_full_test(seed: int) -> None:
    px = _pixels(seed)
    index = RowIndex.of(px, 160)
    P = px.astype(float)
    rng = np.random.default_rng(100 + seed)
    angles = [*rng.uniform(0.0, np.pi, size=40), 0.0, np.pi / 2, np.pi / 4, 1e-12]
    for angle in angles:
        normal = np.array([np.cos(angle), np.sin(angle)])
        point = rng.uniform([0.0, 0.0], [160.0, 120.0])
        for tolerance in (0.5, 3.0, 7.3):
            full = _within(P, point, normal, tolerance, None)
            assert full.any() or tolerance < 1.0
            np.testing.assert_array_equal(_within(P, point, normal, tolerance, index), full)


def test_fit_and_widen_by_rows_equal_the_full_ones() -> None:
    mask = np.zeros((200, 300), dtype=bool)
    yy, xx = np.mgrid[:200, :300]
    mask |= np.abs((xx - 20) * 0.6 - (yy - 10) * 0.8) <= 4.0  # a shaft 8 px wide
    mask |= np.abs((xx - 250) * 0.98 + (yy - 5) * 0.2) <= 3.0  # a second one
    px = pixels_of(mask)
    P = px.astype(float)
    index = RowIndex.of(px, 300)
    near = px[(px[:, 1] < 40) & (px[:, 0] < 80)]
    anchor = np.array([28.0, 20.0])
    a = fit_shaft(P, near, 5.0, 3, anchor, 10.0)
    b = fit_shaft(P, near, 5.0, 3, anchor, 10.0, index)
    np.testing.assert_array_equal(a, b)
    assert a.sum() > 500
    np.testing.assert_array_equal(widen(P, a, 8.0), widen(P, a, 8.0, index))


def test_row_index_needs_row_order() -> None:
    assert RowIndex.of(np.zeros((0, 2), dtype=np.int64), 10) is None
    with pytest.raises(ValueError, match="sorted by row"):
        RowIndex.of(np.array([[3, 2], [1, 2]], dtype=np.int64), 10)
