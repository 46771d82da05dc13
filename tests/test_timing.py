"""Time laws: smooth rest-to-rest profiles that respect their limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trocar.planning.timing import TimeLaw, TimingError, fit_time_law


@settings(max_examples=60)
@given(st.floats(1e-4, 2.0), st.floats(1e-3, 0.5), st.floats(1e-3, 2.0))
def test_time_law_starts_and_stops_at_rest_within_its_limits(
    length: float, speed: float, accel: float
) -> None:
    law = TimeLaw.fit(length, speed, accel)
    t = np.linspace(0.0, law.duration, 20001)
    sigma, rate, acceleration = law.evaluate(t)
    assert sigma[0] == 0.0
    assert sigma[-1] == pytest.approx(length, rel=1e-12, abs=1e-15)
    assert rate[0] == pytest.approx(0.0, abs=1e-15)
    assert rate[-1] == pytest.approx(0.0, abs=1e-12)
    assert abs(acceleration[0]) <= 1e-12
    assert abs(acceleration[-1]) <= 1e-9 * accel
    assert rate.max() <= speed * (1 + 1e-12)
    assert np.abs(acceleration).max() <= accel * (1 + 1e-9)
    assert np.all(np.diff(sigma) >= -1e-15)
    # Rate is the derivative of sigma and acceleration that of the rate.
    dt = t[1] - t[0]
    # Central differences are exact to about a * dt where the acceleration changes.
    np.testing.assert_allclose(np.gradient(sigma, dt)[1:-1], rate[1:-1], atol=accel * dt + 1e-12)
    assert law.duration == pytest.approx(law.ramp_time + length / law.speed)


def test_time_law_without_room_to_cruise_lowers_the_speed() -> None:
    law = TimeLaw.fit(0.001, 0.1, 0.05)
    assert law.speed == pytest.approx(np.sqrt(2 * 0.05 * 0.001 / np.pi))
    assert law.peak_acceleration == pytest.approx(0.05)


def test_fit_time_law_respects_joint_speed_and_acceleration() -> None:
    sigma = np.linspace(0.0, 0.1, 400)
    first = np.outer(np.cos(30 * sigma), np.linspace(1.0, 20.0, 7))
    second = np.outer(-30 * np.sin(30 * sigma), np.linspace(1.0, 20.0, 7))
    speed_limit = np.full(7, 0.2)
    accel_limit = np.full(7, 0.5)
    law = fit_time_law(
        0.1,
        first,
        second,
        progress_speed=0.02,
        progress_acceleration=0.05,
        joint_speed=speed_limit,
        joint_acceleration=accel_limit,
    )
    t = np.linspace(0.0, law.duration, 5001)
    s, rate, acc = law.evaluate(t)
    k = np.clip(np.searchsorted(sigma, s), 0, sigma.size - 1)
    qd = first[k] * rate[:, None]
    qdd = second[k] * rate[:, None] ** 2 + first[k] * acc[:, None]
    assert np.abs(qd).max() <= 0.2 * (1 + 1e-9)
    assert np.abs(qdd).max() <= 0.5 * (1 + 1e-6)


def test_time_law_rejects_non_positive_limits() -> None:
    with pytest.raises(TimingError, match="must be positive"):
        TimeLaw.fit(0.1, 0.0, 1.0)
