"""Blob helpers of detection against direct computations on synthetic images."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest

from trocar.perception import blobs
from trocar.perception.colour import CODES


def test_upsampled_labels_are_the_coarse_pixel_under_each_full_resolution_pixel() -> None:
    rng = np.random.default_rng(4)
    labels = rng.integers(0, 9, size=(23, 31)).astype(np.int32)
    full_h, full_w = 23 * blobs.COARSE + 3, 31 * blobs.COARSE + 2  # the image is not a multiple
    for _ in range(200):
        x, y = int(rng.integers(0, full_w - 1)), int(rng.integers(0, full_h - 1))
        bw, bh = int(rng.integers(1, full_w - x + 1)), int(rng.integers(1, full_h - y + 1))
        rows = np.minimum(np.arange(y, y + bh) // blobs.COARSE, labels.shape[0] - 1)
        cols = np.minimum(np.arange(x, x + bw) // blobs.COARSE, labels.shape[1] - 1)
        expected = labels[rows[:, None], cols[None, :]]
        np.testing.assert_array_equal(blobs._upsampled(labels, (x, y, bw, bh)), expected)


def _hsv_of(rgba: tuple[float, ...]) -> np.ndarray:
    h, s, v = colorsys.rgb_to_hsv(*rgba[:3])
    return np.array([round(h * 180.0) % 180, round(s * 255), round(v * 255)], dtype=np.uint8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_code_bands_are_the_largest_blob_of_each_code_colour(seed: int) -> None:
    """Each code colour painted as a large and a small rectangle on a grey image (HSV)."""
    from trocar.robots import instrument

    rng = np.random.default_rng(seed)
    hsv = np.zeros((400, 640, 3), dtype=np.uint8)
    hsv[..., 2] = 120  # grey: no saturation
    expected = {}
    for k, name in enumerate(CODES):
        colour = _hsv_of(instrument.CODE_RGBA[name])
        x = 20 + 150 * k + int(rng.integers(0, 20))
        y = 30 + int(rng.integers(0, 20))
        w, h = 60 + int(rng.integers(0, 30)), 50 + int(rng.integers(0, 30))
        hsv[y : y + h, x : x + w] = colour  # the band
        hsv[300 : 300 + 12, x : x + 15] = colour  # a smaller blob of the same colour
        expected[name] = (x, y, w, h)
    if seed == 2:  # one colour missing from the image
        name = next(iter(CODES))
        x, y, w, h = expected.pop(name)
        hsv[y : y + h, x : x + w] = (0, 0, 120)
        hsv[300 : 300 + 12, x : x + 15] = (0, 0, 120)
    found = blobs.code_bands(hsv)
    assert set(found) == set(expected)
    for name, box in expected.items():
        mask, got = found[name]
        assert got == box
        assert int(mask.sum()) == box[2] * box[3]
