"""The tool-in-hand estimate: its filter law and noise-adaptive bandwidth, against mathematics."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.control.tool_estimate import NOISE_FLOOR, ToolEstimate, ToolEstimateOptions
from trocar.errors import TrocarError
from trocar.geometry.se3 import make_pose, perturb_pose
from trocar.geometry.so3 import axis_angle, rotation_vector

T = 1.0 / 60.0  # a 60 Hz tracker's update period [s]
#: A tool in the hand: the tip 0.3 m along z of E, turned a little.
X_ET = make_pose(axis_angle(np.array([0.0, 0.6, 0.8]), 0.3), np.array([0.01, -0.02, 0.3]))
#: The tracked frame in the tool frame: 0.415 m up the shaft from the tip (the instrument body).
X_TM = make_pose(np.eye(3), np.array([0.0, 0.0, -0.415]))


def noisy_updates(
    estimate: ToolEstimate, n: int, position_std: float, rotation_std: float, seed: int
) -> list[np.ndarray]:
    """Feed ``n`` noisy measurements of the fixed ``X_ET`` (noise about the tracked frame)."""
    rng = np.random.default_rng(seed)
    M_inv = np.linalg.inv(estimate.X_TM)
    errors = []
    for _ in range(n):
        measured = perturb_pose(X_ET @ estimate.X_TM, rng, position_std, rotation_std) @ M_inv
        estimate.update(measured, T)
        errors.append(estimate.X_EM)
    return errors


def test_the_noise_is_measured_from_the_residuals_and_sets_the_bandwidth() -> None:
    """White noise of s per axis: the estimate finds s (to its sampling error) and trusts each
    part ``floor / s``, since s is above the floor."""
    sp, sr = 2.5e-4, np.deg2rad(0.1)
    estimate = ToolEstimate(X_ET, ToolEstimateOptions(noise_time_s=1e6), T, X_TM)
    noisy_updates(estimate, 3000, sp, sr, seed=1)
    # A running mean of 2998 second differences (3 axes each): relative std about
    # sqrt(35 / 3 / (3 * 2998)) / 2 ~ 3 % of s (the differences of neighbours are correlated).
    np.testing.assert_allclose(estimate.noise, [sp, sr], rtol=0.08)
    np.testing.assert_allclose(estimate.trust, np.array(NOISE_FLOOR) / estimate.noise, rtol=1e-12)


def test_the_noise_of_the_rotation_does_not_enter_the_position_of_the_tracked_frame() -> None:
    """The tracker turns the tracked frame about its own origin: rotation noise alone leaves the
    position part's noise at 0 (full trust) while the tip (0.415 m away) would see 0.4 mm."""
    estimate = ToolEstimate(X_ET, ToolEstimateOptions(), T, X_TM)
    noisy_updates(estimate, 200, 0.0, np.deg2rad(0.1), seed=2)
    assert estimate.noise[0] < 1e-12
    assert estimate.trust[0] == 1.0
    assert estimate.trust[1] < 0.1


def test_the_estimate_passes_the_variance_an_alpha_beta_filter_passes() -> None:
    """At a fixed bandwidth the estimate's steady-state variance per axis is the alpha-beta
    filter's ``(2 a^2 + 2 b - 3 a b) / (a (4 - 2 a - b))`` times the noise's."""
    w, sp = 1.0, 1e-4
    options = ToolEstimateOptions(bandwidth=w, noise_floor=None, rate=(1.0, 1.0))
    estimate = ToolEstimate(X_ET, options, T)
    a, b = estimate.coefficients(T)
    ratio = (2 * a * a + 2 * b - 3 * a * b) / (a * (4 - 2 * a - b))
    poses = noisy_updates(estimate, 40000, sp, 0.0, seed=3)
    error = np.array([p[:3, 3] for p in poses[2000:]]) - X_ET[:3, 3]
    # 38000 strongly correlated samples (time constant ~ 1 / w = 60 updates): a few % of sampling
    # error on the variance.
    np.testing.assert_allclose(error.var(axis=0) / sp**2, ratio, rtol=0.15)


def test_a_noise_free_tracker_keeps_the_full_bandwidth_through_a_creep() -> None:
    """A creep at a constant rate changes the residual only by the filter's own transient (its
    rate starts at 0): the noise stays far below the floor, the trust 1, and after its two
    starting measurements the estimate is the fixed filter's, which follows the ramp without
    lag."""
    rate = np.array([1e-4, -5e-5, 2e-5])  # [m/s] in E
    adaptive = ToolEstimate(X_ET, ToolEstimateOptions(bandwidth=4.0), T, X_TM)
    fixed = ToolEstimate(X_ET, ToolEstimateOptions(bandwidth=4.0, noise_floor=None), T, X_TM)
    for k in range(600):
        measured = X_ET.copy()
        measured[:3, 3] += rate * k * T
        adaptive.update(measured, T)
        if k >= 2:
            fixed.update(measured, T)
        assert adaptive.trust == (1.0, 1.0)
    assert adaptive.noise[0] < NOISE_FLOOR[0] / 1000  # measured 1.9 nm
    np.testing.assert_allclose(adaptive.X_EM, fixed.X_EM, atol=1e-15)
    np.testing.assert_allclose(adaptive.X_ET[:3, 3], X_ET[:3, 3] + rate * 599 * T, atol=1e-9)


def test_a_jump_of_the_grasp_is_not_taken_for_noise() -> None:
    """A noise-free tracker and a 1 mm jump of the grasp: the bound lets the jump raise the
    noise to at most 3 floors (trust >= 1/3), the trust comes back to 1 and the estimate closes
    the jump."""
    estimate = ToolEstimate(X_ET, ToolEstimateOptions(), T, X_TM)
    measured = X_ET.copy()
    trusts = []
    for k in range(400):
        if k == 100:
            measured[:3, 3] += [1e-3, 0.0, 0.0]
        estimate.update(measured, T)
        trusts.append(estimate.trust[0])
    assert min(trusts) >= 1.0 / 3.0 - 1e-12
    assert trusts[-1] == 1.0
    np.testing.assert_allclose(estimate.X_ET[:3, 3], measured[:3, 3], atol=1e-7)


def test_the_tracked_frame_round_trips_and_the_first_measurements_start_the_residuals() -> None:
    estimate = ToolEstimate(X_ET, ToolEstimateOptions(), T, X_TM)
    np.testing.assert_allclose(estimate.X_ET, X_ET, atol=1e-15)
    np.testing.assert_allclose(estimate.X_EM, X_ET @ X_TM, atol=1e-15)
    moved = X_ET @ make_pose(axis_angle(np.array([1.0, 0.0, 0.0]), 1e-3), np.zeros(3))
    estimate.update(moved, T)
    estimate.update(moved, T)
    np.testing.assert_array_equal(estimate.X_ET, X_ET @ X_TM @ np.linalg.inv(X_TM))
    estimate.update(moved, T)
    turned = rotation_vector(X_ET[:3, :3].T @ estimate.X_ET[:3, :3])
    a, _ = estimate.coefficients(T)
    np.testing.assert_allclose(turned, [a * 1e-3, 0.0, 0.0], rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"bandwidth": -1.0}, "tool_bandwidth"),
        ({"rate": (0.01, 0.0)}, "tool_rate"),
        ({"filter": "kalman"}, "tool_filter"),
        ({"noise_floor": (0.0, 1e-4)}, "tool_noise_floor"),
        ({"noise_time_s": 0.0}, "tool_noise_time_s"),
        ({"creep": (1e-5, -1.0)}, "tool_creep"),
    ],
)
def test_bad_options_name_the_option(options: dict[str, object], match: str) -> None:
    with pytest.raises(TrocarError, match=match):
        ToolEstimateOptions(**options)  # type: ignore[arg-type]


def drifting_errors(
    creep: tuple[float, float] | None, rate: float, position_std: float, n: int, seed: int
) -> tuple[ToolEstimate, np.ndarray]:
    """A tracked frame creeping at ``rate`` [m/s] along each axis of E, with white position
    noise: the estimate's errors of the tracked frame's position (n, 3) [m] and the estimate."""
    rng = np.random.default_rng(seed)
    options = ToolEstimateOptions(creep=creep, noise_time_s=1e6)
    estimate = ToolEstimate(X_ET, options, T, X_TM)
    M_inv = np.linalg.inv(X_TM)
    X_EM = X_ET @ X_TM
    errors = np.empty((n, 3))
    for k in range(n):
        true = X_EM.copy()
        true[:3, 3] += rate * k * T
        measured = perturb_pose(true.copy(), rng, position_std, 0.0) @ M_inv
        estimate.update(measured, T)
        errors[k] = estimate.X_EM[:3, 3] - true[:3, 3]
    return estimate, errors


def first_order_gain(w: float) -> float:
    return 1.0 - float(np.exp(-w * T))


def test_above_the_floor_a_part_runs_at_the_creep_optimal_bandwidth() -> None:
    """The bandwidth of a noisy part is ``(4 c^2 / (s^2 T))^(1/3)`` with its measured noise, the
    minimum over ``w`` of a first-order filter's lag ``c / w`` squared plus its noise variance
    ``s^2 w T / 2``; capped at the full bandwidth; ``w f`` without a creep rate."""
    sp, sr = 2.5e-4, np.deg2rad(0.1)
    creep = (1e-5, 2e-5)
    estimate = ToolEstimate(X_ET, ToolEstimateOptions(creep=creep), T, X_TM)
    noisy_updates(estimate, 400, sp, sr, seed=4)
    s = estimate.noise
    for part in (0, 1):
        expected = (4.0 * creep[part] ** 2 / (s[part] ** 2 * T)) ** (1.0 / 3.0)
        assert estimate.noisy_bandwidth(part, T) == pytest.approx(expected, rel=1e-12)
    fast = ToolEstimate(X_ET, ToolEstimateOptions(creep=(1.0, 1.0)), T, X_TM)
    noisy_updates(fast, 10, sp, sr, seed=4)
    assert fast.noisy_bandwidth(0, T) == fast.bandwidth
    plain = ToolEstimate(X_ET, ToolEstimateOptions(creep=None), T, X_TM)
    noisy_updates(plain, 10, sp, sr, seed=4)
    assert plain.noisy_bandwidth(1, T) == pytest.approx(plain.bandwidth * plain.trust[1])


def test_a_constant_grasp_in_white_noise_passes_the_first_order_variance() -> None:
    """A still grasp and white noise of s per axis: the estimate's error variance per axis is a
    first-order filter's ``a / (2 - a) s^2``, ``a = 1 - exp(-w T)`` at the bandwidth it runs."""
    sp = 2.5e-4
    estimate, errors = drifting_errors((1.2e-5, 1.4e-5), 0.0, sp, 30000, seed=5)
    a = first_order_gain(estimate.noisy_bandwidth(0, T))
    # ~30000 samples correlated over 1 / a ~ 70 updates: ~400 independent ones per axis, three
    # axes: ~4 % sampling error on the variance (and ~2 % from the measured noise's own error).
    np.testing.assert_allclose(errors[1000:].var(axis=0) / sp**2, a / (2.0 - a), rtol=0.15)
    np.testing.assert_allclose(errors[1000:].mean(axis=0), 0.0, atol=0.2 * sp * np.sqrt(a))


def test_a_creeping_grasp_is_followed_with_the_first_order_lag() -> None:
    """A creep at the rate c per axis: the estimate lags by ``(1 - a) c T / a`` (a first-order
    filter's steady-state lag behind a ramp), and its mean squared error is the smallest at the
    creep rate it was given: half or twice the rate (bandwidth 0.63 or 1.59 times) pass ~20 %
    more."""
    c, sp = 1.2e-5, 2.5e-4
    mse = {}
    for factor in (0.5, 1.0, 2.0):
        estimate, errors = drifting_errors((c * factor, 1.4e-5), c, sp, 40000, seed=6)
        a = first_order_gain(estimate.noisy_bandwidth(0, T))
        lag = (1.0 - a) * c * T / a
        steady = errors[2000:]
        if factor == 1.0:
            # The lag (about c / w = 14 um) against a sampling error of the mean of about
            # s sqrt(2 / (a n)) sqrt(a / 2) / sqrt(3 axes) ~ 0.8 um (measured spread 1 um on one
            # axis over 6 seeds).
            assert -steady.mean() == pytest.approx(lag, rel=0.15)
            predicted = lag**2 + a / (2.0 - a) * sp**2
            assert np.mean(steady**2) == pytest.approx(predicted, rel=0.15)
        mse[factor] = float(np.mean(steady**2))
    assert mse[1.0] < mse[0.5]
    assert mse[1.0] < mse[2.0]
