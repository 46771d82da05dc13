"""SO(3)/SE(3) helpers obey the group axioms and agree with each other."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from trocar.geometry import (
    axis_angle,
    invert_pose,
    make_pose,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rot_x,
    rot_y,
    rot_z,
    rotation_distance,
    rotation_vector,
    skew,
    translation,
    wrap_angle,
)

angles = st.floats(-10.0, 10.0, allow_nan=False)
vectors = arrays(np.float64, 3, elements=st.floats(-5.0, 5.0, allow_nan=False))
unit_vectors = vectors.filter(lambda v: np.linalg.norm(v) > 1e-3).map(
    lambda v: v / np.linalg.norm(v)
)


@given(angles, unit_vectors)
def test_axis_angle_is_a_proper_rotation_fixing_its_axis(angle: float, axis: np.ndarray) -> None:
    R = axis_angle(axis, angle)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    np.testing.assert_allclose(R @ axis, axis, atol=1e-12)


@given(angles)
def test_elementary_rotations_equal_axis_angle_about_the_unit_axes(angle: float) -> None:
    for rot, axis in ((rot_x, [1, 0, 0]), (rot_y, [0, 1, 0]), (rot_z, [0, 0, 1])):
        np.testing.assert_allclose(rot(angle), axis_angle(np.array(axis, float), angle), atol=1e-12)


@given(vectors, vectors)
def test_skew_matrix_is_the_cross_product(v: np.ndarray, w: np.ndarray) -> None:
    np.testing.assert_allclose(skew(v) @ w, np.cross(v, w), atol=1e-12)
    np.testing.assert_allclose(skew(v).T, -skew(v), atol=0.0)


@given(st.floats(0.0, np.pi - 1e-6), unit_vectors, unit_vectors, angles)
def test_rotation_distance_recovers_the_angle_even_when_tiny(
    angle: float, axis: np.ndarray, other: np.ndarray, base_angle: float
) -> None:
    R0 = axis_angle(other, base_angle)
    R1 = R0 @ axis_angle(axis, angle)
    assert abs(rotation_distance(R0, R1) - angle) <= 1e-9
    tiny = 1e-12
    assert abs(rotation_distance(R0, R0 @ axis_angle(axis, tiny)) - tiny) <= 1e-15


@settings(max_examples=50)
@given(angles, unit_vectors, vectors)
def test_invert_pose_composes_to_identity(angle: float, axis: np.ndarray, p: np.ndarray) -> None:
    X = make_pose(axis_angle(axis, angle), p)
    np.testing.assert_allclose(X @ invert_pose(X), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(invert_pose(X) @ X, np.eye(4), atol=1e-12)


def test_translation_moves_points_and_batches() -> None:
    p = np.array([[1.0, 2.0, 3.0], [0.0, -1.0, 0.5]])
    X = translation(p)
    assert X.shape == (2, 4, 4)
    np.testing.assert_array_equal(X[:, :3, :3], np.broadcast_to(np.eye(3), (2, 3, 3)))
    np.testing.assert_array_equal(X[:, :3, 3], p)


@given(angles)
def test_wrap_angle_stays_in_range_and_keeps_the_direction(angle: float) -> None:
    wrapped = wrap_angle(angle)
    assert -np.pi <= wrapped < np.pi
    assert abs(np.cos(wrapped) - np.cos(angle)) < 1e-12
    assert abs(np.sin(wrapped) - np.sin(angle)) < 1e-12


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 0.3, 1.5, 2.5, math.pi - 1e-9, math.pi])
def test_rotation_vector_inverts_axis_angle(angle: float) -> None:
    axis = np.array([0.36, -0.48, 0.8])
    w = rotation_vector(axis_angle(axis, angle))
    assert np.linalg.norm(w) == pytest.approx(angle, abs=1e-15)
    np.testing.assert_allclose(
        axis_angle(w / max(angle, 1e-300), angle), axis_angle(axis, angle), atol=1e-15
    )


def test_quaternion_reproduces_the_rotation_matrix() -> None:
    rotations = Rotation.random(200, random_state=5).as_matrix()
    special = np.stack([np.diag(d) for d in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])])
    for R in np.concatenate([rotations, special.astype(float)]):
        quaternion = quaternion_from_matrix(R)
        assert np.linalg.norm(quaternion) == pytest.approx(1.0, abs=1e-15)
        assert quaternion[0] >= 0.0
        xyzw = np.roll(quaternion, -1)
        np.testing.assert_allclose(Rotation.from_quat(xyzw).as_matrix(), R, atol=1e-15)
        np.testing.assert_allclose(matrix_from_quaternion(quaternion), R, atol=1e-15)
