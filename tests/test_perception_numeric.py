"""The hot-path helpers of trocar.perception.numeric give numpy's own values, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.perception.numeric import cross3, median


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
