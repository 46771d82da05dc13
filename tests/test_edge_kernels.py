"""The compiled edge and line kernels against the same arithmetic written as numpy expressions.

The kernels promise the numpy expressions' results bit for bit (float32 colours summed over the
channels left to right); the references below are those expressions, written out independently.
"""

from __future__ import annotations

import numpy as np
import pytest

from trocar.perception.edge_kernels import step_windows, strip_rows
from trocar.perception.shaft_line import _best_line, widen
from trocar.perception.subpixel import FLAT_LEVELS, MIN_NORM


def _pixels(image: np.ndarray, steep: bool, along: np.ndarray, across: np.ndarray) -> np.ndarray:
    return image[along, across] if steep else image[across, along]


def _coverage(v: np.ndarray, min_norm: float) -> np.ndarray:
    """Coverages (n, 2) of columns 1, 2 of v (n, 4, 3) between column 0 (out) and 3 (in)."""
    c_in, c_out = v[:, 3], v[:, 0]
    span = c_in - c_out
    norm = (span * span).sum(axis=1)
    norm = np.where(norm < min_norm, np.nan, norm)
    dot = ((v[:, 1:3] - c_out[:, None]) * span[:, None]).sum(axis=2)
    return np.clip(dot / norm[:, None], 0.0, 1.0)


def strip_reference(image, steep, rows, lo, hi):
    offsets = np.array([-3, -2, -1, 0, 1])
    raw_lo = _pixels(image, steep, rows[:, None], lo[:, None] + offsets)
    raw_hi = _pixels(image, steep, rows[:, None], hi[:, None] - offsets)

    def flat(raw: np.ndarray) -> np.ndarray:
        d = raw[:, 0].astype(np.int16) - raw[:, 1].astype(np.int16)
        return np.abs(d).max(axis=1) <= FLAT_LEVELS

    a_lo = _coverage(raw_lo[:, 1:].astype(np.float32), MIN_NORM)
    a_hi = _coverage(raw_hi[:, 1:].astype(np.float32), MIN_NORM)
    left = lo + 0.5 - a_lo[:, 1] - a_lo[:, 0]
    right = hi - 0.5 + a_hi[:, 1] + a_hi[:, 0]
    return (left + right) / 2.0, flat(raw_lo) & flat(raw_hi)


def window_reference(image, steep, rows, start, half=3, min_norm=400.0):
    v = _pixels(image, steep, rows[:, None], start[:, None] + np.arange(2 * half + 1))
    v = v.astype(np.float32)
    flat = (np.abs(v[:, 0] - v[:, 1]).max(axis=1) <= FLAT_LEVELS) & (
        np.abs(v[:, -1] - v[:, -2]).max(axis=1) <= FLAT_LEVELS
    )
    c_a, c_b = (v[:, 0] + v[:, 1]) / 2.0, (v[:, -1] + v[:, -2]) / 2.0
    span = c_b - c_a
    norm = (span * span).sum(axis=1)
    norm = np.where(norm < min_norm, np.nan, norm)
    alpha = np.clip(((v - c_a[:, None]) * span[:, None]).sum(axis=2) / norm[:, None], 0.0, 1.0)
    return start - 0.5 + (1.0 - alpha).sum(axis=1), flat


def _image(rng: np.random.Generator) -> np.ndarray:
    """Smooth colour fields with steps and noise: flat, sloped and contrasting rows all occur."""
    h, w = 90, 110
    base = rng.uniform(0, 255, (1, 1, 3)) + np.zeros((h, w, 3))
    ys, xs = np.mgrid[0:h, 0:w]
    for _ in range(4):
        side = (xs - rng.uniform(0, w)) * rng.normal() + (ys - rng.uniform(0, h)) * rng.normal() > 0
        base[side] = base[side] * 0.3 + rng.uniform(0, 255, 3) * 0.7
    noisy = base + rng.normal(0.0, rng.choice([0.5, 4.0, 12.0]), base.shape)
    return np.clip(np.round(noisy), 0, 255).astype(np.uint8)


def _strip_case(rng, image, steep, n_across):
    lo = rng.integers(3, n_across - 12, 200)
    hi = lo + rng.integers(2, 8, 200)
    return (lo, hi), (FLAT_LEVELS, MIN_NORM), ()


def _window_case(rng, image, steep, n_across):
    start = rng.integers(0, n_across - 7, 200)
    return (start,), (3, FLAT_LEVELS, 400.0), (3, 400.0)


CASES = {
    "strip_rows": (strip_rows, strip_reference, _strip_case),
    "step_windows": (step_windows, window_reference, _window_case),
}


@pytest.mark.parametrize("steep", [True, False])
@pytest.mark.parametrize("kernel", sorted(CASES))
def test_kernels_equal_the_numpy_expressions(kernel: str, steep: bool) -> None:
    compiled, reference, case = CASES[kernel]
    rng = np.random.default_rng(4)
    nan = finite = 0
    for _ in range(30):
        image = _image(rng)
        n_along, n_across = (image.shape[0], image.shape[1]) if steep else image.shape[1::-1]
        rows = rng.integers(0, n_along, 200)
        where, settings, reference_settings = case(rng, image, steep, n_across)
        value, flat = compiled(image, steep, rows, *where, *settings)
        ref_value, ref_flat = reference(image, steep, rows, *where, *reference_settings)
        assert np.array_equal(flat, ref_flat)
        assert np.array_equal(value, ref_value, equal_nan=True)
        nan, finite = nan + np.isnan(value).sum(), finite + np.isfinite(value).sum()
    # Both the unread rows and the read ones were compared.
    assert nan > 100
    assert finite > 1000


def test_best_line_is_the_line_through_most_points() -> None:
    rng = np.random.default_rng(6)
    for _ in range(20):
        score = rng.integers(0, 200, (300, 2)).astype(float)
        a = rng.uniform(0, 200, (50, 2))
        angle = rng.uniform(0, np.pi, 50)
        normal = np.column_stack([-np.sin(angle), np.cos(angle)])
        counts = [
            np.count_nonzero(np.abs((score - a[j]) @ normal[j]) <= 3.0) for j in range(len(a))
        ]
        assert _best_line(score, a, normal, 3.0) == int(np.argmax(counts))


def test_widen_refits_to_the_band_around_the_line() -> None:
    rng = np.random.default_rng(7)
    # Pixels of a band 6 px wide along a slanted line, and scattered ones off it.
    t = rng.uniform(0, 300, 3000)
    d, n = np.array([0.8, 0.6]), np.array([-0.6, 0.8])
    band = np.array([40.0, 20.0]) + t[:, None] * d + rng.uniform(-3, 3, (3000, 1)) * n
    pixels = np.vstack([np.round(band), rng.integers(0, 300, (500, 2))]).astype(float)
    core = np.zeros(len(pixels), dtype=bool)
    core[:1000] = True
    kept = widen(pixels, core, 6.0)
    # The reference: two rounds of a total-least-squares refit and the 5 px band around it.
    keep = core
    for _ in range(2):
        P = pixels[keep]
        mean = P.mean(axis=0)
        _, vectors = np.linalg.eigh((P - mean).T @ (P - mean))
        normal = vectors[:, 0]
        keep = np.abs((pixels - mean) @ normal) <= 5.0
    assert np.count_nonzero(kept != keep) <= 2
    assert kept[:3000].mean() > 0.99
