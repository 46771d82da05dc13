"""Grasp quality: force closure and the Ferrari-Canny epsilon against analytic cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from trocar.control.grasp_quality import (
    GraspQuality,
    GraspQualityError,
    contact_wrenches,
    grasp_quality,
)
from trocar.errors import TrocarError

ORIGIN = np.zeros(3)


def ring_grasp(n: int = 3, radius: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """N contacts equally spaced on a cylinder's circumference (z = 0), normals to the axis."""
    a = 2.0 * np.pi * np.arange(n) / n
    p = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)], axis=-1)
    return p, -p / radius


def ring_frames(p: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Contact frames (rows: normal, tangent, tangent) as MuJoCo's contact.frame reshaped."""
    z = np.broadcast_to([0.0, 0.0, 1.0], normals.shape)
    return np.stack([normals, z, np.cross(normals, z)], axis=1)


# Seven frictionless contacts on the faces of the box [-0.03, 0.03] x [-0.02, 0.02] x [-0.01, 0.01]
# (found by random search, rounded to 1 mm): force closure with the minimum number of contacts.
BOX_HALF = np.array([0.03, 0.02, 0.01])
BOX_POINTS = np.array(
    [
        [0.003, 0.020, -0.009],
        [-0.011, 0.016, 0.010],
        [-0.018, -0.012, 0.010],
        [-0.030, -0.013, 0.006],
        [-0.014, -0.020, -0.009],
        [0.030, -0.001, -0.006],
        [-0.009, 0.001, -0.010],
    ]
)
BOX_NORMALS = np.array(
    [[0, -1, 0], [0, 0, -1], [0, 0, -1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, 0, 1]], dtype=float
)


def brute_force_epsilon(points: np.ndarray) -> float:
    """Smallest origin-to-facet distance by trying every hyperplane through 6 of the points.

    Independent of Qhull: a hyperplane through 6 affinely independent points with all points on
    one side supports a facet; the smallest such distance is epsilon.
    """
    subsets = np.array(list(itertools.combinations(range(points.shape[0]), 6)))
    base = points[subsets]
    _, s, vt = np.linalg.svd(base[:, 1:] - base[:, :1])
    normal = vt[:, -1]
    independent = s[:, -1] > 1e-9 * s[:, 0]
    offset = np.einsum("kd,kd->k", normal, base[:, 0])
    side = points @ normal.T - offset
    below, above = np.all(side <= 1e-12, axis=0), np.all(side >= -1e-12, axis=0)
    distance = np.where(below, offset, -offset)
    return float(np.min(distance[independent & (below | above)]))


def lp_interior_margin(points: np.ndarray) -> float:
    """Max t with sum(l) = 1, l >= t, W^T l = 0: > 0 iff 0 is a strictly positive combination."""
    n = points.shape[0]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    a_eq = np.zeros((7, n + 1))
    a_eq[:6, :n] = points.T
    a_eq[6, :n] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    a_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    res = linprog(
        c, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq, b_eq=b_eq, bounds=[(None, None)] * (n + 1)
    )
    assert res.status == 0
    return float(-res.fun)


def test_two_antipodal_frictional_contacts_on_a_sphere_are_not_force_closure() -> None:
    p = np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]])
    for mu in (0.3, 1.0, 5.0):
        q = grasp_quality(p, -p / 0.02, friction=mu, center=ORIGIN)
        assert not q.force_closure
        assert q.epsilon == 0.0
        assert "5 of 6" in q.reason


def test_any_two_contacts_cannot_resist_torque_about_the_line_joining_them() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = rng.normal(size=(2, 3))
        n = rng.normal(size=(2, 3))
        q = grasp_quality(p, n, friction=2.0, center=rng.normal(size=3), length=1.0)
        assert not q.force_closure
        axis = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
        for w in contact_wrenches(p, n, friction=2.0, center=p[0], length=1.0):
            np.testing.assert_allclose(w[:, 3:] @ axis, 0.0, atol=1e-12)


def test_three_contacts_at_120_deg_on_a_cylinder_are_force_closure_with_any_friction() -> None:
    p, n = ring_grasp()
    for mu in (0.05, 0.3, 1.0):
        q = grasp_quality(p, n, friction=mu, center=ORIGIN)
        assert q.force_closure, q.reason
        assert q.epsilon > 0.0
        assert q.reason == ""
        assert q.n_wrenches == 24


def test_three_frictionless_contacts_are_not_force_closure() -> None:
    p, n = ring_grasp()
    q = grasp_quality(p, n, friction=0.0, center=ORIGIN)
    assert not q.force_closure
    assert "at least 7" in q.reason


def test_three_collinear_contacts_are_not_force_closure() -> None:
    p = np.array([[-0.02, 0.0, 0.0], [0.0, 0.0, 0.0], [0.02, 0.0, 0.0]])
    n = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    q = grasp_quality(p, n, friction=1.0, center=ORIGIN, length=0.02)
    assert not q.force_closure
    assert "5 of 6" in q.reason


def test_closure_agrees_with_an_independent_linear_program() -> None:
    p, n = ring_grasp()
    for mu in (0.0, 0.2, 1.0):
        w = np.concatenate(contact_wrenches(p, n, friction=mu, center=ORIGIN, length=0.01))
        margin = lp_interior_margin(w)
        closure = grasp_quality(p, n, friction=mu, center=ORIGIN).force_closure
        assert closure == (margin > 1e-9 and np.linalg.matrix_rank(w) == 6)


def test_epsilon_grows_with_friction() -> None:
    p, n = ring_grasp()
    eps = [grasp_quality(p, n, friction=mu, center=ORIGIN).epsilon for mu in (0.1, 0.3, 0.5, 1.0)]
    assert np.all(np.diff(eps) > 0.0), eps
    np.testing.assert_allclose(eps, [0.048826, 0.162210, 0.275925, 0.554694], rtol=1e-5)


def test_epsilon_matches_a_brute_force_facet_enumeration() -> None:
    p, n = ring_grasp()
    for mu, m in ((0.3, 4), (0.8, 4), (0.5, 5)):
        w = np.concatenate(
            contact_wrenches(p, n, friction=mu, center=ORIGIN, length=0.01, n_edges=m)
        )
        q = grasp_quality(p, n, friction=mu, center=ORIGIN, n_edges=m)
        assert q.epsilon == pytest.approx(brute_force_epsilon(w), rel=1e-9)


def test_epsilon_is_the_support_function_minimum_along_random_directions() -> None:
    p, n = ring_grasp()
    w = np.concatenate(contact_wrenches(p, n, friction=0.5, center=ORIGIN, length=0.01))
    eps = grasp_quality(p, n, friction=0.5, center=ORIGIN).epsilon
    u = np.random.default_rng(2).normal(size=(20_000, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    support = np.max(u @ w.T, axis=1)
    assert np.min(support) >= eps - 1e-12
    assert np.min(support) < 1.5 * eps


def test_epsilon_is_invariant_to_a_rigid_motion_of_the_whole_grasp() -> None:
    p, n = ring_grasp()
    frames = ring_frames(p, n)
    R = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    t = np.array([0.4, -0.2, 1.3])
    c = np.array([0.001, 0.002, -0.001])
    before = grasp_quality(p, frames, friction=0.4, center=c, length=0.012)
    after = grasp_quality(p @ R.T + t, frames @ R.T, friction=0.4, center=R @ c + t, length=0.012)
    assert after.epsilon == pytest.approx(before.epsilon, rel=1e-9)
    # With normals only, the cone edges are placed by a fixed rule: close, not exact.
    normals_only = grasp_quality(p @ R.T + t, n @ R.T, friction=0.4, center=R @ c + t, length=0.012)
    assert normals_only.epsilon == pytest.approx(before.epsilon, rel=0.05)


def test_scaling_grasp_and_characteristic_length_together_leaves_epsilon_unchanged() -> None:
    p, n = ring_grasp()
    base = grasp_quality(p, n, friction=0.5, center=ORIGIN, length=0.02)
    scaled = grasp_quality(10.0 * p, n, friction=0.5, center=ORIGIN, length=0.2)
    assert scaled.epsilon == pytest.approx(base.epsilon, rel=1e-9)
    # The default length is the largest contact radius, so it scales with the grasp.
    assert grasp_quality(p, n, friction=0.5, center=ORIGIN).length == pytest.approx(0.01)


def test_a_longer_characteristic_length_shrinks_the_torque_axes() -> None:
    p, n = ring_grasp()
    eps = [grasp_quality(p, n, friction=0.5, center=ORIGIN, length=s).epsilon for s in (0.01, 0.1)]
    assert eps[1] < eps[0]


def test_a_frictionless_box_needs_seven_contacts() -> None:
    q = grasp_quality(BOX_POINTS, BOX_NORMALS, friction=0.0, center=ORIGIN)
    assert q.force_closure, q.reason
    assert q.epsilon == pytest.approx(
        brute_force_epsilon(
            np.concatenate(
                contact_wrenches(
                    BOX_POINTS, BOX_NORMALS, friction=0.0, center=ORIGIN, length=q.length
                )
            )
        ),
        rel=1e-9,
    )
    for drop in range(7):
        keep = np.arange(7) != drop
        six = grasp_quality(BOX_POINTS[keep], BOX_NORMALS[keep], friction=0.0, center=ORIGIN)
        assert not six.force_closure
        assert "at least 7" in six.reason


def test_six_frictionless_face_centre_contacts_on_a_box_are_not_force_closure() -> None:
    eye = np.eye(3)
    p = np.concatenate([eye * BOX_HALF, -eye * BOX_HALF])
    q = grasp_quality(p, -p / np.linalg.norm(p, axis=1, keepdims=True), friction=0.0, center=ORIGIN)
    assert not q.force_closure


def test_linf_epsilon_is_between_l1_and_n_times_l1() -> None:
    p, n = ring_grasp()
    for mu in (0.2, 0.7):
        l1 = grasp_quality(p, n, friction=mu, center=ORIGIN).epsilon
        linf = grasp_quality(p, n, friction=mu, center=ORIGIN, metric="linf")
        assert linf.force_closure
        assert linf.n_wrenches == 9**3
        assert l1 < linf.epsilon <= 3.0 * l1 + 1e-12


def test_linf_of_two_contacts_is_not_force_closure() -> None:
    p = np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]])
    assert not grasp_quality(p, -p, friction=1.0, center=ORIGIN, metric="linf").force_closure


def test_a_nearly_degenerate_set_is_reported_not_raised() -> None:
    p, n = ring_grasp()
    p = p.copy()
    p[:, 2] = 0.0
    q = grasp_quality(p, n, friction=1e-13, center=ORIGIN)
    assert isinstance(q, GraspQuality)
    assert not q.force_closure
    assert q.reason


def test_result_is_frozen() -> None:
    p, n = ring_grasp()
    q = grasp_quality(p, n, friction=0.5, center=ORIGIN)
    with pytest.raises(AttributeError):
        q.epsilon = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"friction": -0.1}, "friction"),
        ({"friction": [0.1, 0.2]}, "friction"),
        ({"length": 0.0}, "length"),
        ({"n_edges": 2}, "n_edges"),
        ({"metric": "l2"}, "metric"),
    ],
)
def test_bad_options_raise_a_clear_error(kwargs: dict[str, object], message: str) -> None:
    p, n = ring_grasp()
    options: dict[str, object] = {"friction": 0.5, "center": ORIGIN, **kwargs}
    with pytest.raises(GraspQualityError, match=message):
        grasp_quality(p, n, **options)  # type: ignore[arg-type]


def test_bad_directions_and_zero_normals_raise() -> None:
    p, n = ring_grasp()
    with pytest.raises(GraspQualityError, match="directions"):
        grasp_quality(p, n[:2], friction=0.5, center=ORIGIN)
    with pytest.raises(GraspQualityError, match="nonzero"):
        grasp_quality(p, np.zeros((3, 3)), friction=0.5, center=ORIGIN)
    with pytest.raises(TrocarError):
        grasp_quality(p, n, friction=0.5, center=[0.0, 0.0])


def test_too_large_linf_space_raises() -> None:
    rng = np.random.default_rng(3)
    p = rng.normal(size=(7, 3))
    with pytest.raises(GraspQualityError, match="Minkowski"):
        grasp_quality(p, -p, friction=0.5, center=ORIGIN, metric="linf")
