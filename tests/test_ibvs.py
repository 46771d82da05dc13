"""The IBVS law: interaction matrix, exponential convergence, and the map to joint rates."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.control.ibvs import (
    IbvsGains,
    IbvsLaw,
    camera_to_joint_rates,
    interaction_matrix,
    normalised,
)
from trocar.errors import TrocarError
from trocar.geometry.so3 import axis_angle
from trocar.kinematics import fk, jacobian

K = np.array([[762.7, 0.0, 639.5], [0.0, 762.7, 359.5], [0.0, 0.0, 1.0]])
#: Four corners of a 0.10 x 0.15 m rectangle on the plane z = 0 of W.
POINTS_W = np.array(
    [[-0.05, -0.075, 0.0], [0.05, -0.075, 0.0], [0.05, 0.075, 0.0], [-0.05, 0.075, 0.0]]
)


def looking_down(p: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    """Camera pose (OpenCV axes) at ``p`` looking along -z of W, turned by ``yaw`` about it."""
    X = np.eye(4)
    X[:3, :3] = axis_angle(np.array([0.0, 0.0, 1.0]), yaw) @ np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = p
    return X


def pixels(X_WC: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) and depths (N,) of POINTS_W in the camera at X_WC."""
    P_C = (POINTS_W - X_WC[:3, 3]) @ X_WC[:3, :3]
    uvw = P_C @ K.T
    return uvw[:, :2] / uvw[:, 2:], P_C[:, 2]


def moved(X_WC: np.ndarray, twist_C: np.ndarray, dt: float) -> np.ndarray:
    """The camera pose after moving with ``twist_C`` (in C) for ``dt``."""
    R = X_WC[:3, :3]
    w = R @ twist_C[3:]
    out = X_WC.copy()
    angle = float(np.linalg.norm(w)) * dt
    if angle > 0.0:
        out[:3, :3] = axis_angle(w / np.linalg.norm(w), angle) @ R
    out[:3, 3] += R @ twist_C[:3] * dt
    return out


def test_interaction_matrix_matches_finite_differences_of_the_projection() -> None:
    X = looking_down(np.array([0.01, -0.02, 0.3]), yaw=0.2)
    X[:3, :3] = axis_angle(np.array([1.0, 0.2, 0.0]) / np.hypot(1.0, 0.2), 0.1) @ X[:3, :3]
    uv, Z = pixels(X)
    L = interaction_matrix(normalised(uv, K), Z)
    h = 1e-6
    for i in range(6):
        twist = np.zeros(6)
        twist[i] = 1.0
        uv1, _ = pixels(moved(X, twist, h))
        numeric = (normalised(uv1, K) - normalised(uv, K)).reshape(-1) / h
        np.testing.assert_allclose(L[:, i], numeric, atol=1e-4)


def test_the_error_decays_exponentially_at_the_proportional_gain() -> None:
    goal_pose = looking_down(np.array([0.0, 0.0, 0.25]))
    goal, _ = pixels(goal_pose)
    X = looking_down(np.array([0.03, -0.02, 0.30]), yaw=0.3)
    kp, dt = 3.0, 1e-3
    law = IbvsLaw(IbvsGains(kp=kp, v_max=10.0, w_max=10.0))
    e0 = np.linalg.norm(normalised(pixels(X)[0], K) - normalised(goal, K))
    ratios = []
    for k in range(4000):
        uv, Z = pixels(X)
        e = np.linalg.norm(normalised(uv, K) - normalised(goal, K))
        ratios.append((k * dt, e / e0))
        X = moved(X, law.twist(k * dt, uv, goal, Z, K), dt)
    t, r = np.array(ratios).T
    # With the interaction matrix evaluated at the current points the decay is exponential at the
    # gain only to first order: within 15 % of exp(-kp t) over the first second.
    np.testing.assert_allclose(r[t <= 1.0], np.exp(-kp * t[t <= 1.0]), rtol=0.15, atol=2e-3)
    assert np.all(np.diff(r) < 0.0)
    np.testing.assert_allclose(X[:3, 3], goal_pose[:3, 3], atol=1e-6)
    np.testing.assert_allclose(X[:3, :3], goal_pose[:3, :3], atol=1e-5)


def test_speed_limits_bound_the_twist() -> None:
    law = IbvsLaw(IbvsGains(kp=50.0, v_max=0.1, w_max=0.5))
    X = looking_down(np.array([0.2, 0.0, 0.5]), yaw=1.0)
    goal, _ = pixels(looking_down(np.array([0.0, 0.0, 0.25])))
    uv, Z = pixels(X)
    twist = law.twist(0.0, uv, goal, Z, K)
    assert np.linalg.norm(twist[:3]) <= 0.1 + 1e-12
    assert np.linalg.norm(twist[3:]) <= 0.5 + 1e-12
    assert twist[3] == 0.0
    assert twist[4] == 0.0


def test_camera_twist_maps_to_joint_rates_that_move_the_camera_so() -> None:
    q = np.array([0.3, 0.6, -0.2, -1.3, 0.4, 0.9, 0.1])
    X_EC = np.eye(4)
    X_EC[:3, 3] = [0.02, 0.0, 0.12]
    X_EC[:3, :3] = axis_angle(np.array([0.0, 0.0, 1.0]), 0.5)
    X_WC = fk(q) @ X_EC
    twist = np.array([0.05, -0.02, 0.03, 0.1, -0.2, 0.3])
    qd = camera_to_joint_rates(
        twist, R_WC=X_WC[:3, :3], p_WC=X_WC[:3, 3], p_WE=fk(q)[:3, 3], J_E=jacobian(q), damping=0.0
    )
    h = 1e-6
    X1 = fk(q + h * qd) @ X_EC
    np.testing.assert_allclose((X1[:3, 3] - X_WC[:3, 3]) / h, X_WC[:3, :3] @ twist[:3], atol=1e-5)
    dR = X1[:3, :3] @ X_WC[:3, :3].T
    w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2 * h)
    np.testing.assert_allclose(w, X_WC[:3, :3] @ twist[3:], atol=1e-5)


def test_bad_depths_gains_and_axes_are_refused_with_their_names() -> None:
    with pytest.raises(TrocarError, match="depths"):
        interaction_matrix(np.zeros((2, 2)), np.array([0.3, np.nan]))
    with pytest.raises(TrocarError, match="kp"):
        IbvsGains(kp=-1.0)
    with pytest.raises(TrocarError, match="allowed: vx"):
        IbvsLaw(controlled=("vq",))
