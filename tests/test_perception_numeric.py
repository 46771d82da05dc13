"""The hot-path helpers (trocar.perception.numeric, blobs.coarse_samples) give numpy's values."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from trocar.perception.blobs import COARSE, coarse_area, coarse_samples
from trocar.perception.numeric import cross3, median, pixels_at
from trocar.perception.stereo import fit_line


@pytest.mark.parametrize("n", [1, 2, 3, 10, 11, 600, 2001])
def test_median_equals_numpy(n: int) -> None:
    rng = np.random.default_rng(n)
    for values in (rng.normal(size=n), rng.integers(0, 9, size=n)):
        copy = values.copy()
        assert median(values) == float(np.median(values))
        np.testing.assert_array_equal(values, copy)  # the input is left as it was


def test_median_rejects_empty() -> None:
    with pytest.raises(ValueError, match="values"):
        median(np.zeros(0))


def test_cross3_equals_numpy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3) * 1e3
        np.testing.assert_array_equal(cross3(a, b), np.cross(a, b))
    e = np.eye(3)
    np.testing.assert_array_equal(cross3(e[0], e[1]), e[2])


@pytest.mark.parametrize("shape", [(720, 1280, 3), (536, 848, 3), (717, 1275, 3), (8, 4)])
def test_coarse_samples_are_the_strided_pixels(shape: tuple[int, ...]) -> None:
    image = np.random.default_rng(len(shape)).integers(0, 256, size=shape, dtype=np.uint8)
    for view in (image, image[3:, 1:]):
        np.testing.assert_array_equal(coarse_samples(view), view[::COARSE, ::COARSE])


def test_fit_line_mean_is_numpys_sum() -> None:
    rng = np.random.default_rng(7)
    for n in (2, 3, 100, 2201):
        points = rng.normal(size=(n, 2)) * 300.0
        mean, direction = fit_line(points)
        np.testing.assert_array_equal(mean, points.sum(axis=0) / n)
        assert abs(float(np.linalg.norm(direction)) - 1.0) < 1e-12
    # Points on a line: its direction (up to sign).
    t = rng.uniform(-50.0, 50.0, size=30)
    _, direction = fit_line(np.column_stack([3.0 + 0.6 * t, -1.0 + 0.8 * t]))
    assert abs(abs(float(direction @ np.array([0.6, 0.8]))) - 1.0) < 1e-12


def test_coarse_area_is_opencvs_area_resize() -> None:
    rng = np.random.default_rng(11)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(4, 300, size=2))
        if rng.random() < 0.7:
            h, w = h // COARSE * COARSE + COARSE, w // COARSE * COARSE + COARSE
        mask = (rng.random((h, w)) < rng.random()).astype(np.uint8)
        expected = cv2.resize(mask, (w // COARSE, h // COARSE), interpolation=cv2.INTER_AREA)
        np.testing.assert_array_equal(coarse_area(mask), expected)


def test_pixels_at_is_fancy_indexing() -> None:
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, size=(40, 70, 3), dtype=np.uint8)
    ys = rng.integers(0, 40, size=(25, 7))
    xs = rng.integers(0, 70, size=(25, 7))
    for im in (image, image.transpose(1, 0, 2)[:, :40]):  # contiguous, then a strided view
        y, x = (ys, xs) if im is image else (xs % im.shape[0], ys % im.shape[1])
        np.testing.assert_array_equal(pixels_at(im, y, x), im[y, x])
    np.testing.assert_array_equal(pixels_at(image[..., 0].copy(), ys, xs), image[..., 0][ys, xs])
