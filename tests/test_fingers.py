"""Per-finger tactile force control (paper Fig. 2): sign, magnitude, limits and a closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.control.fingers import (
    FingerControlError,
    FingerForceControl,
    FingerForceGains,
    closing_direction,
    finger_forces,
    free_path_point,
)
from trocar.kinematics.barrett import finger_fk
from trocar.robots import bh282

HI = float(bh282.PROXIMAL_RANGE[1])


def test_finger_forces_sum_the_24_cells_of_each_pad_in_sensor_order() -> None:
    tactile = np.zeros(96)
    tactile[0:24] = 0.1
    tactile[24 + 5] = 2.0
    tactile[48:72] = 0.05
    tactile[72:] = 7.0  # the palm is not a finger
    np.testing.assert_allclose(finger_forces(tactile), [2.4, 2.0, 1.2], rtol=1e-12)
    assert finger_forces(np.zeros((5, 96))).shape == (5, 3)


def test_closing_direction_is_the_unit_tangent_of_the_free_motion_path() -> None:
    for finger, spread, u in ((1, 0.4, 0.3), (2, 0.4, 1.2), (3, 0.0, 2.0)):
        h = 1e-6
        fd = (free_path_point(spread, u + h, finger) - free_path_point(spread, u - h, finger)) / h
        np.testing.assert_allclose(
            closing_direction(spread, u, finger), fd / np.linalg.norm(fd), atol=1e-8
        )


def test_zero_force_error_gives_zero_correction() -> None:
    control = FingerForceControl()
    state = control.initial_state(spread=0.2, flex=[0.4, 0.8, 1.1])
    out = control.step(state, force=[1.0, 2.0, 0.5], reference=[1.0, 2.0, 0.5])
    np.testing.assert_array_equal(out.step, 0.0)
    np.testing.assert_allclose(out.ctrl, [0.2, 0.4, 0.8, 1.1], atol=1e-12)


def test_too_little_force_closes_and_too_much_opens_by_kp_dt_e() -> None:
    gains = FingerForceGains()
    control = FingerForceControl(gains)
    state = control.initial_state(spread=0.3, flex=[0.6, 0.6, 0.6])
    out = control.step(state, force=[0.0, 2.0, 1.0], reference=[0.5, 1.5, 1.0])
    expected = gains.kp * gains.dt * np.array([0.5, -0.5, 0.0])
    np.testing.assert_allclose(out.step, expected, rtol=1e-12)  # no derivative kick at start
    assert out.ctrl[1] > 0.6 > out.ctrl[2]
    assert out.ctrl[3] == pytest.approx(0.6, abs=1e-12)
    for k, finger in ((0, 1), (1, 2)):
        moved = free_path_point(0.3, out.ctrl[k + 1], finger) - free_path_point(0.3, 0.6, finger)
        assert np.linalg.norm(moved) == pytest.approx(abs(expected[k]), rel=1e-3)
        assert np.sign(moved @ closing_direction(0.3, 0.6, finger)) == np.sign(expected[k])


def test_derivative_term_adds_kd_times_the_error_change() -> None:
    gains = FingerForceGains(kp=0.0, kd=1e-5)
    control = FingerForceControl(gains)
    state = control.initial_state(spread=0.0, flex=[0.5, 0.5, 0.5])
    first = control.step(state, force=[0.0, 0.0, 0.0], reference=[1.0, 1.0, 1.0])
    second = control.step(first.state, force=[0.5, 0.0, 1.5], reference=[1.0, 1.0, 1.0])
    np.testing.assert_allclose(second.step, 1e-5 * np.array([-0.5, 0.0, -1.5]), rtol=1e-12)


def test_target_speed_is_rate_limited() -> None:
    gains = FingerForceGains(max_speed=0.02)
    out = FingerForceControl(gains).step(
        FingerForceControl(gains).initial_state(spread=0.0, flex=[0.5, 0.5, 0.5]),
        force=[0.0, 0.0, 500.0],
        reference=[500.0, 0.0, 0.0],
    )
    np.testing.assert_allclose(out.step, [2e-5, 0.0, -2e-5], rtol=1e-12)


def test_references_saturate_at_the_proximal_range_and_report_it() -> None:
    control = FingerForceControl(FingerForceGains(max_speed=1.0))
    state = control.initial_state(spread=0.5, flex=[HI - 1e-4, 1e-4, 1.0])
    for _ in range(50):
        out = control.step(state, force=[0.0, 9.0, 0.0], reference=[9.0, 0.0, 0.0])
        state = out.state
    np.testing.assert_allclose(out.ctrl[1:], [HI, 0.0, 1.0], atol=1e-12)
    np.testing.assert_array_equal(out.saturated, [True, True, False])
    # No wind-up: the saturated finger moves off its limit on the first tick of opposite error.
    back = control.step(state, force=[9.0, 0.0, 0.0], reference=[0.0, 9.0, 0.0])
    assert back.ctrl[1] < HI
    assert back.ctrl[2] > 0.0


def test_spread_is_held_and_shared_by_the_first_actuator() -> None:
    control = FingerForceControl()
    state = control.initial_state(spread=1.1, flex=[0.5, 0.5, 0.5])
    out = control.step(state, force=[0.0, 0.0, 0.0], reference=[1.0, 1.0, 1.0])
    assert out.ctrl[0] == 1.1
    assert out.ctrl.shape == (4,)


def spring_loop(
    gains: FingerForceGains, *, stiffness: float, f_ref: float, lag: float, seconds: float
) -> np.ndarray:
    """Finger 1 closes onto a spring (contact at flex 0.7 rad); first-order servo lag [s]."""
    control = FingerForceControl(gains)
    state = control.initial_state(spread=0.2, flex=[0.5, 0.5, 0.5])
    u = 0.5  # actual flex angle of finger 1 [rad]
    p_c = free_path_point(0.2, 0.7, 1)
    n_c = closing_direction(0.2, 0.7, 1)
    forces = []
    for _ in range(int(seconds / gains.dt)):
        tip = finger_fk([0.2, u, u / 3])
        f = stiffness * max(0.0, float((tip - p_c) @ n_c))
        forces.append(f)
        out = control.step(state, force=[f, 0.0, 0.0], reference=[f_ref, 0.0, 0.0])
        state = out.state
        u += min(1.0, gains.dt / lag) * (out.ctrl[1] - u)
    return np.array(forces)


# Documented condition: kp * stiffness * lag <= 0.3 (here 0.003 .. 0.3).
@pytest.mark.parametrize(
    ("stiffness", "lag"), [(600.0, 0.0001), (600.0, 0.01), (3000.0, 0.001), (300.0, 0.02)]
)
def test_closed_loop_on_a_spring_converges_to_the_reference_without_overshoot(
    stiffness: float, lag: float
) -> None:
    f = spring_loop(FingerForceGains(), stiffness=stiffness, f_ref=2.0, lag=lag, seconds=2.5)
    assert f[0] == 0.0  # starts in free motion
    assert abs(f[-1] - 2.0) < 1e-3 * 2.0
    assert np.max(f) <= 2.0 * 1.01  # overshoot below 1 %


def test_bad_gains_and_inputs_raise_a_clear_error() -> None:
    with pytest.raises(FingerControlError, match="kp"):
        FingerForceGains(kp=-1.0)
    with pytest.raises(FingerControlError, match="dt"):
        FingerForceGains(dt=0.0)
    control = FingerForceControl()
    with pytest.raises(FingerControlError, match="flex"):
        control.initial_state(spread=0.0, flex=[0.0, 3.0, 0.0])
    with pytest.raises(FingerControlError, match="spread"):
        control.initial_state(spread=-0.5, flex=[0.0, 0.0, 0.0])
    state = control.initial_state(spread=0.0, flex=[0.0, 0.0, 0.0])
    with pytest.raises(FingerControlError, match="reference"):
        control.step(state, force=[0.0, 0.0, 0.0], reference=[-1.0, 0.0, 0.0])


def test_a_servo_too_slow_for_the_contact_stiffness_overshoots() -> None:
    f = spring_loop(FingerForceGains(), stiffness=3000.0, f_ref=2.0, lag=0.01, seconds=2.0)
    assert np.max(f) > 2.0 * 1.3  # kp * stiffness * lag = 1.5, outside the documented bound
    assert abs(f[-1] - 2.0) < 1e-3 * 2.0
