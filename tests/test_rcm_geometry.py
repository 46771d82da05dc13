"""Fulcrum and tool frames, the fulcrum effect, fulcrum estimation and RCM metrics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from trocar.geometry import rot_x, rot_y, rot_z, rotation_distance
from trocar.rcm.frames import (
    DirectionError,
    flange_target,
    spherical_coordinates,
    spherical_frame,
    tool_in_flange,
    tool_rotation,
)
from trocar.rcm.fulcrum import estimate_fulcrum, fulcrum_effect
from trocar.rcm.metrics import (
    rcm_error,
    rcm_error_components,
    rcm_error_vector,
    spin_split,
    wall_contact,
)

coords = st.floats(-1.0, 1.0, allow_nan=False)
points = arrays(np.float64, 3, elements=coords)
inward = points.filter(lambda v: np.linalg.norm(v) > 1e-2 and v[2] < -0.05 * np.linalg.norm(v))
angles = st.floats(-np.pi, np.pi, allow_nan=False)


@given(inward, angles)
def test_tool_frames_are_right_handed_and_point_along_the_shaft(d: np.ndarray, roll: float) -> None:
    R = tool_rotation(d, roll)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R[:, 2], d / np.linalg.norm(d), atol=1e-12)


def test_tool_frame_is_continuous_through_the_port_axis() -> None:
    # Directions crossing the port axis -z_F in a straight sweep: the frame turns smoothly.
    tilt = np.linspace(-0.2, 0.2, 4001)
    d = np.stack([np.sin(tilt), np.zeros_like(tilt), -np.cos(tilt)], axis=1)
    R = tool_rotation(d)
    steps = rotation_distance(R[:-1], R[1:])
    np.testing.assert_allclose(steps, tilt[1] - tilt[0], rtol=1e-9)
    np.testing.assert_array_equal(tool_rotation([0.0, 0.0, -1.0]), rot_x(np.pi))
    # The paper's frame spins by pi across the same sweep.
    a = np.where(tilt >= 0, 0.0, np.pi)
    paper = spherical_frame(a, np.abs(tilt))
    assert rotation_distance(paper[1999], paper[2001]) > 3.0


@given(angles, st.floats(0.05, np.pi / 2, allow_nan=False), angles)
def test_paper_frame_flipped_is_the_tool_frame_with_roll_minus_azimuth(
    a: float, b: float, roll: float
) -> None:
    paper = spherical_frame(a, b)
    np.testing.assert_allclose(paper, rot_z(a) @ rot_y(b), atol=1e-12)
    flipped = paper @ rot_x(np.pi)
    np.testing.assert_allclose(tool_rotation(-paper[:, 2], -a), flipped, atol=1e-9)
    rho, a2, b2 = spherical_coordinates(0.3 * paper[:, 2])
    assert rho == pytest.approx(0.3)
    assert b2 == pytest.approx(b, abs=1e-12)
    assert np.cos(a2) == pytest.approx(np.cos(a), abs=1e-9)


def test_a_shaft_pointing_out_of_the_body_is_rejected() -> None:
    with pytest.raises(DirectionError, match=r"out of the body along \+z_F"):
        tool_rotation([0.0, 0.0, 1.0])
    with pytest.raises(DirectionError, match="nonzero"):
        tool_rotation([0.0, 0.0, 0.0])


@given(inward.map(lambda v: 0.2 * v), st.floats(0.01, 0.6, allow_nan=False))
def test_fulcrum_effect_is_collinear_and_keeps_distance(p: np.ndarray, length: float) -> None:
    out = fulcrum_effect(p, length)
    r = np.linalg.norm(p)
    assert np.linalg.norm(np.cross(out, p)) <= 1e-12
    assert np.linalg.norm(out) == pytest.approx(abs(length - r), abs=1e-12)
    assert np.linalg.norm(out - p) == pytest.approx(length, abs=1e-12)
    if length > r:
        assert out @ p < 0


def test_fulcrum_effect_maps_a_lateral_tip_line_to_a_curve_outside() -> None:
    s = np.linspace(0, 1, 11)[:, None]
    line = (1 - s) * np.array([0, 0, -0.1]) + s * np.array([0, 0.1, -0.1])
    out = fulcrum_effect(line, 0.4)
    deviation = np.cross(out[-1] - out[0], out[5] - out[0])
    assert np.linalg.norm(deviation) > 1e-4
    axial = fulcrum_effect(np.array([[0, 0, -0.05], [0, 0, -0.15]]), 0.4)
    np.testing.assert_allclose(axial[:, :2], 0.0, atol=1e-15)


def test_estimate_fulcrum_recovers_the_common_point_of_lines() -> None:
    rng = np.random.default_rng(0)
    fulcrum = np.array([0.53, 0.06, 1.4])
    d = rng.normal(size=(8, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = fulcrum + rng.uniform(-0.3, 0.3, size=(8, 1)) * d
    np.testing.assert_allclose(estimate_fulcrum(p, d), fulcrum, atol=1e-12)


def test_rcm_error_is_the_distance_to_the_line_by_the_closest_point() -> None:
    rng = np.random.default_rng(1)
    O_F = rng.normal(size=(200, 3))
    p = rng.normal(size=(200, 3))
    x = rng.normal(size=(200, 3))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    t = ((O_F - p) * x).sum(1, keepdims=True)
    closest = p + t * x
    np.testing.assert_allclose(
        rcm_error(O_F, p, x), np.linalg.norm(O_F - closest, axis=1), atol=1e-12
    )
    np.testing.assert_allclose(rcm_error_vector(O_F, p, x), O_F - closest, atol=1e-12)


def test_error_components_resolve_the_error_in_the_tool_axes() -> None:
    R = tool_rotation([0.1, -0.2, -1.0], 0.3)
    shaft_point = np.array([0.01, 0.02, -0.05])
    O_F = shaft_point + 1e-6 * R[:, 0] - 2e-6 * R[:, 1] + 0.03 * R[:, 2]
    e_y, e_z = rcm_error_components(O_F, shaft_point, R)
    assert e_y == pytest.approx(1e-6, abs=1e-15)
    assert e_z == pytest.approx(-2e-6, abs=1e-15)
    e = rcm_error(O_F, shaft_point, R[:, 2])
    assert np.hypot(e_y, e_z) == pytest.approx(e, rel=1e-9)
    sy, sz = spin_split(e, 0.3)
    assert np.hypot(sy, sz) == pytest.approx(e, rel=1e-12)


def test_wall_offset_is_error_over_cos_gamma_and_force_is_lambda_e_s() -> None:
    O_F = np.zeros(3)
    n = np.array([0.0, 0.0, 1.0])
    tilt = 0.5
    x = np.array([np.sin(tilt), 0.0, -np.cos(tilt)])
    # Shaft through a point 2 mm beside the port in the wall plane, along y.
    crossing = np.array([0.0, 0.002, 0.0])
    p = crossing - 0.1 * x
    contact = wall_contact(O_F, n, p, x, stiffness=500.0)
    np.testing.assert_allclose(contact.crossing, crossing, atol=1e-15)
    assert contact.e_s == pytest.approx(0.002, abs=1e-15)
    np.testing.assert_allclose(contact.force, [0.0, -1.0, 0.0], atol=1e-12)
    # Offset along x (the tilt direction): e = e_s cos(tilt), gamma = tilt.
    crossing = np.array([0.002, 0.0, 0.0])
    contact = wall_contact(O_F, n, crossing - 0.1 * x, x, stiffness=500.0)
    e = rcm_error(O_F, crossing, x)
    assert e == pytest.approx(0.002 * np.cos(tilt), rel=1e-12)
    assert contact.e_s == pytest.approx(e / np.cos(tilt), rel=1e-12)


def test_flange_target_inverts_the_tool_and_port_chain() -> None:
    X_WF = np.eye(4)
    X_WF[:3, :3] = rot_x(-0.27)
    X_WF[:3, 3] = [0.53, 0.06, 1.40]
    X_WB = np.eye(4)
    X_WB[2, 3] = 1.0
    X_ET = tool_in_flange([0.0, 0.05, 0.45], [0.0, 0.0, 1.0])
    tip = np.array([0.0, 0.02, -0.1])
    R_FT = tool_rotation(tip, 0.2)
    X_BE = flange_target(X_WF, tip, R_FT, X_ET, X_WB)
    X_WT = X_WB @ X_BE @ X_ET
    np.testing.assert_allclose(X_WT[:3, 3], X_WF[:3, :3] @ tip + X_WF[:3, 3], atol=1e-12)
    # The shaft line through the tip passes through the fulcrum.
    assert rcm_error(X_WF[:3, 3], X_WT[:3, 3], X_WT[:3, 2]) <= 1e-12


@pytest.mark.parametrize("d", [[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0], [0.3, -0.2, -0.9]])
def test_tool_in_flange_puts_the_shaft_on_z_of_the_tip_frame(d: list[float]) -> None:
    X = tool_in_flange([0.01, 0.0, 0.3], d)
    np.testing.assert_allclose(X[:3, 2], np.array(d) / np.linalg.norm(d), atol=1e-12)
    np.testing.assert_allclose(X[:3, :3].T @ X[:3, :3], np.eye(3), atol=1e-12)
    assert np.linalg.det(X[:3, :3]) == pytest.approx(1.0)
