"""Tip paths against closed forms, finite differences, independent evaluations and polylines."""

from __future__ import annotations

import json
import math
from itertools import pairwise
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, special

from trocar.errors import NonFiniteError, ShapeError, TrocarError, UnknownNameError
from trocar.rcm.paths import (
    Arc,
    Bezier,
    BSpline,
    Circle,
    Helix,
    HermiteSpline,
    Line,
    PathParameterError,
    PathRejectedError,
    RollProfile,
    TipPath,
    check_path,
    path_from_description,
    plane_basis,
    reference_circle,
    reference_helix,
    require_path_inside,
    rp3b_line,
)

BEZIER_POINTS = ((0.0, 0.0, -0.1), (0.05, 0.0, -0.12), (0.05, 0.05, -0.08), (0.0, 0.1, -0.1))
HERMITE_POINTS = ((0.0, 0.0, -0.1), (0.02, 0.03, -0.12), (0.05, 0.05, -0.1), (0.06, 0.02, -0.09))
HERMITE_TANGENTS = ((0.03, 0.0, 0.0), (0.03, 0.03, 0.0), (0.0, 0.03, 0.01), (0.0, -0.02, 0.0))
BSPLINE_POINTS = (
    (0.0, 0.0, -0.1),
    (0.02, 0.0, -0.12),
    (0.04, 0.03, -0.1),
    (0.05, 0.06, -0.11),
    (0.03, 0.08, -0.1),
    (0.0, 0.09, -0.09),
)


def all_paths() -> dict[str, TipPath]:
    return {
        "line": rp3b_line(),
        "circle": reference_circle(),
        "tilted_circle": Circle((0.01, 0.0, -0.1), 0.03, normal=(1.0, 2.0, 3.0), phase=0.7),
        "arc": Arc((0.0, 0.0, -0.1), 0.05, sweep=-2.0, normal=(1.0, 1.0, 0.0), phase=0.3),
        "helix": reference_helix(direction="deeper"),
        "hermite": HermiteSpline(HERMITE_POINTS, HERMITE_TANGENTS),
        "bezier": Bezier(*BEZIER_POINTS),
        "bspline": BSpline(BSPLINE_POINTS),
    }


PATHS = all_paths()
NAMES = sorted(PATHS)


def polyline_length(path: TipPath, s0: float = 0.0, s1: float = 1.0, n: int = 200_001) -> float:
    p = path.position(np.linspace(s0, s1, n))
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


# --- end points -------------------------------------------------------------------------------


def test_every_path_starts_and_ends_exactly_at_its_defining_points() -> None:
    line = rp3b_line()
    assert np.array_equal(line.position(0.0), [0.0, 0.0, -0.1])
    assert np.array_equal(line.position(1.0), [0.0, 0.1, -0.1])
    bezier = Bezier(*BEZIER_POINTS)
    assert np.array_equal(bezier.position(0.0), BEZIER_POINTS[0])
    assert np.array_equal(bezier.position(1.0), BEZIER_POINTS[3])
    hermite = HermiteSpline(HERMITE_POINTS, HERMITE_TANGENTS)
    assert np.array_equal(hermite.position(0.0), HERMITE_POINTS[0])
    assert np.array_equal(hermite.position(1.0), HERMITE_POINTS[-1])
    bspline = BSpline(BSPLINE_POINTS)
    assert np.array_equal(bspline.position(0.0), BSPLINE_POINTS[0])
    assert np.array_equal(bspline.position(1.0), BSPLINE_POINTS[-1])
    np.testing.assert_allclose(reference_circle().position(0.0), [0.1, 0.0, -0.1], atol=1e-17)
    helix = reference_helix(direction="deeper")
    np.testing.assert_allclose(helix.position(0.0), [0.1, 0.0, -0.3], atol=1e-16)
    np.testing.assert_allclose(helix.position(1.0), [0.1, 0.0, -0.45], atol=1e-15)


def test_arc_ends_at_phase_plus_sweep() -> None:
    arc = PATHS["arc"]
    assert isinstance(arc, Arc)
    e1, e2, _ = plane_basis(arc.normal, arc.x_axis)
    end = arc.phase + arc.sweep
    expected = arc.center + arc.radius * (math.cos(end) * e1 + math.sin(end) * e2)
    np.testing.assert_allclose(arc.position(1.0), expected, atol=1e-16)


@pytest.mark.parametrize("normal", [(0, 0, 1), (0, 0, -1), (1, 0, 0), (1, 2, 3), (0, 1e-9, -1)])
def test_circle_closes_bit_for_bit(normal: tuple[float, float, float]) -> None:
    circle = Circle((0.01, -0.02, -0.1), 0.04, normal=normal, phase=1.3)
    assert np.array_equal(circle.position(1.0), circle.position(0.0))
    assert np.array_equal(circle.derivative(1.0), circle.derivative(0.0))


def test_hermite_interpolates_its_points_and_tangents_per_segment() -> None:
    hermite = HermiteSpline(HERMITE_POINTS, HERMITE_TANGENTS)
    knots = np.arange(4) / 3
    np.testing.assert_allclose(hermite.position(knots), HERMITE_POINTS, atol=1e-16)
    # dp/ds = (N - 1) dp/du with N - 1 = 3 segments of uniform width.
    np.testing.assert_allclose(hermite.derivative(knots) / 3, HERMITE_TANGENTS, atol=1e-15)


def test_hermite_is_c1_at_its_interior_knots() -> None:
    hermite = HermiteSpline(HERMITE_POINTS, HERMITE_TANGENTS)
    for knot in (1 / 3, 2 / 3):
        below, above = knot - 1e-12, knot + 1e-12
        np.testing.assert_allclose(hermite.position(below), hermite.position(above), atol=1e-13)
        np.testing.assert_allclose(hermite.derivative(below), hermite.derivative(above), atol=1e-10)


# --- independent evaluations ------------------------------------------------------------------


def bernstein(points: Any, s: float) -> np.ndarray:
    P0, P1, P2, P3 = (np.asarray(p, dtype=float) for p in points)
    t = 1.0 - s
    return t**3 * P0 + 3 * t**2 * s * P1 + 3 * t * s**2 * P2 + s**3 * P3


def de_casteljau(points: Any, s: float) -> np.ndarray:
    level = [np.asarray(p, dtype=float) for p in points]
    while len(level) > 1:
        level = [(1 - s) * a + s * b for a, b in pairwise(level)]
    return level[0]


def cox_de_boor(knots: list[float], j: int, k: int, s: float) -> float:
    """Basis function N_j,k at s (right-continuous; the last span is closed at s = 1)."""
    if k == 0:
        last = knots[j + 1] == knots[-1] and knots[j] < knots[j + 1]
        inside = knots[j] <= s < knots[j + 1] or (last and s == knots[-1])
        return 1.0 if inside else 0.0
    value = 0.0
    if knots[j + k] > knots[j]:
        value += (s - knots[j]) / (knots[j + k] - knots[j]) * cox_de_boor(knots, j, k - 1, s)
    if knots[j + k + 1] > knots[j + 1]:
        value += (
            (knots[j + k + 1] - s)
            / (knots[j + k + 1] - knots[j + 1])
            * cox_de_boor(knots, j + 1, k - 1, s)
        )
    return value


def test_bezier_matches_the_bernstein_formula_and_de_casteljau() -> None:
    bezier = Bezier(*BEZIER_POINTS)
    for s in np.linspace(0.0, 1.0, 41):
        np.testing.assert_allclose(bezier.position(s), bernstein(BEZIER_POINTS, s), atol=1e-16)
        np.testing.assert_allclose(bezier.position(s), de_casteljau(BEZIER_POINTS, s), atol=1e-16)


def test_bspline_matches_an_independent_cox_de_boor_evaluation() -> None:
    n = len(BSPLINE_POINTS)
    knots = [0.0] * 4 + [i / (n - 3) for i in range(1, n - 3)] + [1.0] * 4
    bspline = BSpline(BSPLINE_POINTS)
    np.testing.assert_array_equal(bspline.knots, knots)
    Q = np.asarray(BSPLINE_POINTS)
    for s in np.linspace(0.0, 1.0, 37):
        expected = sum(cox_de_boor(knots, j, 3, s) * Q[j] for j in range(n))
        np.testing.assert_allclose(bspline.position(s), expected, atol=1e-16)


def test_bspline_end_derivatives_follow_the_first_and_last_legs() -> None:
    bspline = BSpline(BSPLINE_POINTS)
    Q = np.asarray(BSPLINE_POINTS)
    segments = len(Q) - 3
    np.testing.assert_allclose(bspline.derivative(0.0), 3 * segments * (Q[1] - Q[0]), atol=1e-14)
    np.testing.assert_allclose(bspline.derivative(1.0), 3 * segments * (Q[-1] - Q[-2]), atol=1e-14)


def test_circle_in_the_xy_plane_is_the_reference_formula() -> None:
    circle = reference_circle()
    s = np.linspace(0.0, 1.0, 25)
    expected = np.stack(
        [0.1 * np.cos(2 * np.pi * s), 0.1 * np.sin(2 * np.pi * s), np.full_like(s, -0.1)], -1
    )
    np.testing.assert_allclose(circle.position(s), expected, atol=1e-16)


def test_reference_helix_is_beta_per_turn_along_z() -> None:
    for direction, sign in (("deeper", -1.0), ("shallower", 1.0)):
        helix = reference_helix(direction=direction)  # type: ignore[arg-type]
        s_ref = np.linspace(0.0, 3.0, 31)  # the paper's s in [0, tau], tau = 3 turns
        p = helix.position(s_ref / 3.0)
        np.testing.assert_allclose(p[:, 2], -0.3 + sign * 0.05 * s_ref, atol=1e-15)
        circle = 0.1 * np.stack([np.cos(2 * np.pi * s_ref), np.sin(2 * np.pi * s_ref)], -1)
        np.testing.assert_allclose(p[:, :2], circle, atol=1e-15)


def test_rp3b_line_is_0_1_m_deep_and_0_1_m_sideways() -> None:
    line = rp3b_line()
    assert line.length == pytest.approx(0.1, abs=1e-17)
    np.testing.assert_array_equal(line.reversed().position(1.0), [0.0, 0.0, -0.1])
    assert check_path(line, max_insertion=0.2).success


# --- derivatives and tangents -----------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_derivatives_match_central_finite_differences(name: str) -> None:
    path = PATHS[name]
    h = 1e-6
    # Away from spline knots, where the second and third derivatives jump.
    s = np.linspace(0.013, 0.987, 23) + 0.0017
    s = s[np.abs(s * 3 - np.round(s * 3)) > 1e-3]
    s = s[np.abs(s * 5 - np.round(s * 5)) > 1e-3]
    s = s[np.abs(s * 3 - np.round(s * 3)) > 1e-3]
    scale = path.length
    fd1 = (path.position(s + h) - path.position(s - h)) / (2 * h)
    np.testing.assert_allclose(path.derivative(s), fd1, atol=1e-7 * scale * 10)
    fd2 = (path.derivative(s + h) - path.derivative(s - h)) / (2 * h)
    np.testing.assert_allclose(path.second_derivative(s), fd2, atol=1e-5 * scale * 10)
    fd3 = (path.second_derivative(s + h) - path.second_derivative(s - h)) / (2 * h)
    np.testing.assert_allclose(path._third_derivative(s), fd3, atol=1e-3 * scale * 10)


@pytest.mark.parametrize("name", NAMES)
def test_tangent_is_the_unit_derivative(name: str) -> None:
    path = PATHS[name]
    s = np.linspace(0.0, 1.0, 101)
    t = path.tangent(s)
    np.testing.assert_allclose(np.linalg.norm(t, axis=-1), 1.0, atol=1e-15)
    d = path.derivative(s)
    np.testing.assert_allclose(np.cross(t, d), 0.0, atol=1e-15 * path.length * 100)
    assert np.all(np.einsum("ij,ij->i", t, d) > 0.0)


def test_tangent_at_a_stationary_start_is_the_limit_direction() -> None:
    # P1 = P0: p'(0) = 0, the curve leaves along P2 - P0.
    bezier = Bezier((0, 0, -0.1), (0, 0, -0.1), (0.03, 0.04, -0.1), (0.1, 0.0, -0.1))
    np.testing.assert_allclose(bezier.tangent(0.0), [0.6, 0.8, 0.0], atol=1e-15)
    np.testing.assert_allclose(bezier.tangent(1e-9), [0.6, 0.8, 0.0], atol=1e-7)
    # P2 = P3: arrives along P3 - P1.
    arrive = Bezier((0, 0, -0.1), (0.0, 0.0, -0.2), (0.03, 0.04, -0.2), (0.03, 0.04, -0.2))
    np.testing.assert_allclose(arrive.tangent(1.0), [0.6, 0.8, 0.0], atol=1e-15)
    # P0 = P1 = P2: a straight line traversed as s^3.
    cubic = Bezier((0, 0, -0.1), (0, 0, -0.1), (0, 0, -0.1), (0.0, 0.3, -0.5))
    np.testing.assert_allclose(cubic.tangent(0.0), [0.0, 0.6, -0.8], atol=1e-15)


def test_tangent_flips_across_a_cusp_like_the_curve() -> None:
    # A planar cubic with p'(1/2) = 0: it goes out to the cusp and comes back.
    cusp = Bezier((0, 0, -0.1), (0.1, 0.0, -0.1), (0.0, 0.0, -0.1), (0.1, 0.0, -0.1))
    np.testing.assert_allclose(cusp.derivative(0.5), 0.0, atol=1e-16)
    np.testing.assert_allclose(cusp.tangent([0.5 - 1e-9, 0.5, 0.5 + 1e-9])[:, 0], [1, 1, 1])


# --- arc length -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_length_matches_a_dense_polyline(name: str) -> None:
    path = PATHS[name]
    assert path.length == pytest.approx(polyline_length(path), rel=1e-6)


def test_constant_speed_lengths_are_the_closed_forms() -> None:
    assert rp3b_line().length == math.dist((0, 0, -0.1), (0, 0.1, -0.1))
    assert reference_circle().length == 2 * math.pi * 0.1
    helix = Helix((0.0, 0.0, -0.3), 0.1, pitch=0.05, turns=3)
    assert helix.length == pytest.approx(3 * math.sqrt((2 * math.pi * 0.1) ** 2 + 0.05**2), 1e-15)
    arc = Arc((0, 0, -0.1), 0.05, sweep=-2.5)
    assert arc.length == pytest.approx(0.05 * 2.5, rel=1e-15)


def quadratic_bezier_length(Q0: np.ndarray, Q1: np.ndarray, Q2: np.ndarray) -> float:
    """Closed form of the length of the quadratic Bezier (1-t)^2 Q0 + 2 (1-t) t Q1 + t^2 Q2."""
    a, b = Q0 - 2 * Q1 + Q2, Q1 - Q0
    A, B, C = a @ a, 2 * (a @ b), b @ b

    def F(t: float) -> float:
        q = math.sqrt(A * t * t + B * t + C)
        return (2 * A * t + B) * q / (4 * A) + (4 * A * C - B * B) / (8 * A**1.5) * math.log(
            2 * math.sqrt(A) * q + 2 * A * t + B
        )

    return 2 * (F(1.0) - F(0.0))


def test_numeric_length_of_an_elevated_quadratic_matches_its_closed_form() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        Q0, Q1, Q2 = rng.uniform(-0.1, 0.1, size=(3, 3))
        bezier = Bezier(Q0, Q0 + 2 / 3 * (Q1 - Q0), Q2 + 2 / 3 * (Q1 - Q2), Q2)
        assert bezier.length == pytest.approx(quadratic_bezier_length(Q0, Q1, Q2), rel=1e-12)


def test_numeric_length_through_a_cusp_is_exact() -> None:
    # x(s) = a s (1 - s) (3 - s) runs out to x(s*) and back to 0: the speed has a kink at s*.
    a = 0.1
    bezier = Bezier((0, 0, -0.1), (a, 0, -0.1), (2 * a / 3, 0, -0.1), (0, 0, -0.1))
    turn = (8 - math.sqrt(28)) / 6
    farthest = a * turn * (1 - turn) * (3 - turn)
    assert bezier.length == pytest.approx(2 * farthest, rel=1e-12)
    # l(s) is flat at the cusp, so s(l) is only as good as sqrt(rounding) there; l(s(l)) is exact.
    s = float(bezier.s_at_arc_length(farthest))
    assert float(bezier.arc_length(s)) == pytest.approx(farthest, abs=1e-12)
    assert s == pytest.approx(turn, abs=1e-6)
    np.testing.assert_allclose(bezier.tangent([turn - 1e-6, turn + 1e-6]), [[1, 0, 0], [-1, 0, 0]])


def test_numeric_lengths_match_adaptive_quadpack() -> None:
    for name in ("hermite", "bezier", "bspline"):
        path = PATHS[name]
        edges = path._breakpoints()
        total = sum(
            integrate.quad(
                lambda s, path=path: float(path.speed(s)),
                a,
                b,
                epsabs=0.0,
                epsrel=1e-13,
                limit=200,
            )[0]
            for a, b in pairwise(edges)
        )
        assert path.length == pytest.approx(total, rel=1e-12)


class Ellipse(TipPath):
    """An ellipse through the generic numeric arc length; its perimeter is 4 a E(1 - b^2/a^2)."""

    kind = "ellipse"

    def __init__(self, a: float, b: float) -> None:
        self.a, self.b = a, b

    def _position(self, s: np.ndarray) -> np.ndarray:
        w = 2 * np.pi * s
        return np.stack([self.a * np.cos(w), self.b * np.sin(w), np.full_like(w, -0.1)], -1)

    def _derivative(self, s: np.ndarray) -> np.ndarray:
        w = 2 * np.pi * s
        return 2 * np.pi * np.stack([-self.a * np.sin(w), self.b * np.cos(w), 0 * w], -1)

    def _second_derivative(self, s: np.ndarray) -> np.ndarray:
        return -((2 * np.pi) ** 2) * (self._position(s) - [0.0, 0.0, -0.1])

    def _third_derivative(self, s: np.ndarray) -> np.ndarray:
        return -((2 * np.pi) ** 2) * self._derivative(s)

    def _parameters(self) -> dict[str, Any]:
        return {"a": self.a, "b": self.b}

    def reversed(self) -> TipPath:
        raise NotImplementedError


def test_generic_arc_length_of_an_ellipse_matches_the_elliptic_integral() -> None:
    ellipse = Ellipse(0.1, 0.02)
    assert ellipse.length == pytest.approx(4 * 0.1 * special.ellipe(1 - 0.2**2), rel=1e-13)
    # A quarter of the perimeter lies between s = 0 and s = 1/4 by symmetry.
    assert float(ellipse.arc_length(0.25)) == pytest.approx(ellipse.length / 4, rel=1e-13)
    assert float(ellipse.s_at_arc_length(ellipse.length / 2)) == pytest.approx(0.5, abs=1e-13)


@pytest.mark.parametrize("name", NAMES)
def test_arc_length_on_sub_intervals_matches_polylines(name: str) -> None:
    path = PATHS[name]
    s = np.array([0.0, 0.11, 0.37, 0.5, 0.81, 1.0])
    partial = path.arc_length(s)
    assert partial[0] == 0.0
    assert partial[-1] == path.length
    for a, b, la, lb in zip(s[:-1], s[1:], partial[:-1], partial[1:], strict=False):
        assert lb - la == pytest.approx(polyline_length(path, a, b, 40_001), rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_sampling_by_arc_length_is_even_and_hits_both_ends(name: str) -> None:
    path = PATHS[name]
    s = path.sample_by_arc_length(37)
    assert s.shape == (37,)
    assert s[0] == 0.0
    assert s[-1] == 1.0
    assert np.all(np.diff(s) > 0.0)
    spacing = np.diff(path.arc_length(s))
    np.testing.assert_allclose(spacing, path.length / 36, rtol=1e-9)
    # Independently: the polyline length of each piece.
    for a, b in pairwise(s[:4]):
        assert polyline_length(path, a, b, 20_001) == pytest.approx(path.length / 36, rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_s_at_arc_length_inverts_the_arc_length(name: str) -> None:
    path = PATHS[name]
    distance = np.linspace(0.0, path.length, 53)
    s = path.s_at_arc_length(distance)
    np.testing.assert_allclose(path.arc_length(s), distance, rtol=0.0, atol=1e-12)
    assert s[0] == 0.0
    assert s[-1] == 1.0
    u = np.linspace(0.0, 1.0, 29)
    np.testing.assert_allclose(path.s_at_arc_length(path.arc_length(u)), u, atol=1e-11)


def test_vectorised_shapes() -> None:
    path = PATHS["bezier"]
    s = np.full((2, 5), 0.3)
    assert path.position(s).shape == (2, 5, 3)
    assert path.tangent(s).shape == (2, 5, 3)
    assert path.arc_length(s).shape == (2, 5)
    assert path.position(0.3).shape == (3,)
    assert path.s_at_arc_length(np.full((4, 1), 0.01)).shape == (4, 1)


# --- reversal, description --------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_reversed_traverses_the_same_curve_backwards(name: str) -> None:
    path = PATHS[name]
    back = path.reversed()
    assert type(back) is type(path)
    s = np.linspace(0.0, 1.0, 61)
    np.testing.assert_allclose(back.position(s), path.position(1.0 - s), atol=1e-15)
    np.testing.assert_allclose(back.tangent(s), -path.tangent(1.0 - s), atol=1e-12)
    assert back.length == pytest.approx(path.length, rel=1e-13)
    np.testing.assert_allclose(back.reversed().position(s), path.position(s), atol=1e-15)


@pytest.mark.parametrize("name", NAMES)
def test_description_is_json_and_rebuilds_the_path(name: str) -> None:
    path = PATHS[name]
    description = json.loads(json.dumps(path.describe()))
    assert description["kind"] == path.kind
    rebuilt = path_from_description(description)
    s = np.linspace(0.0, 1.0, 17)
    np.testing.assert_allclose(rebuilt.position(s), path.position(s), atol=1e-15)


def test_description_errors_name_the_allowed_kinds_and_keys() -> None:
    with pytest.raises(UnknownNameError, match=r"unknown path kind 'spiral'; allowed: arc, "):
        path_from_description({"kind": "spiral"})
    with pytest.raises(PathParameterError, match=r"unknown keys \['q'\], missing keys \['p2'\]"):
        path_from_description({"kind": "line", "p1": [0, 0, -0.1], "q": 1})


# --- plane basis ------------------------------------------------------------------------------


def test_plane_basis_defaults() -> None:
    e1, e2, n = plane_basis((0, 0, 2))
    np.testing.assert_array_equal(np.stack([e1, e2, n]), np.eye(3))
    e1, e2, n = plane_basis((0, 0, -1))
    np.testing.assert_array_equal(np.stack([e1, e2, n]), np.diag([1.0, -1.0, -1.0]))
    e1, e2, n = plane_basis((-3, 0, 0))
    np.testing.assert_allclose(np.stack([e1, e2, n]), [[0, 1, 0], [0, 0, -1], [-1, 0, 0]])
    e1, _, _ = plane_basis((0, 0, 1), x_axis=(1, 1, 5))
    np.testing.assert_allclose(e1, [2**-0.5, 2**-0.5, 0], atol=1e-16)


vectors = st.tuples(*[st.floats(-1.0, 1.0) for _ in range(3)]).filter(
    lambda v: math.hypot(*v) > 1e-3
)


@given(vectors)
def test_plane_basis_is_orthonormal_and_right_handed(normal: tuple[float, float, float]) -> None:
    e1, e2, n = plane_basis(normal)
    R = np.stack([e1, e2, n], axis=1)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(n, np.asarray(normal) / np.linalg.norm(normal), atol=1e-15)


# --- validation -------------------------------------------------------------------------------


def test_a_line_through_the_port_plane_fails_where_it_crosses_the_margin() -> None:
    line = Line((0.0, 0.0, -0.05), (0.0, 0.0, 0.05))
    result = check_path(line, max_insertion=0.3, min_depth=0.005)
    assert not result.success
    assert result.violation == "port_plane"
    assert result.first_bad_s == pytest.approx(0.5 - 0.005 / 0.1, abs=1e-9)
    assert result.first_bad_point is not None
    assert result.first_bad_point[2] >= -0.005
    assert "leaves the body at s = 0.450000000" in result.reason
    assert "(0.000, 0.000, -5.000) mm" in result.reason
    assert "min_depth = 5.000 mm" in result.reason


def test_a_path_that_starts_outside_fails_at_s_zero() -> None:
    result = check_path(Line((0.0, 0.0, 0.01), (0.0, 0.0, -0.1)), max_insertion=0.3)
    assert not result.success
    assert result.first_bad_s == 0.0
    assert result.violation == "port_plane"


def test_a_line_too_deep_for_the_instrument_fails_where_it_exceeds_the_insertion() -> None:
    line = Line((0.0, 0.0, -0.05), (0.0, 0.0, -0.4))
    result = check_path(line, max_insertion=0.3)
    assert not result.success
    assert result.violation == "insertion"
    assert result.first_bad_s == pytest.approx(0.25 / 0.35, abs=1e-9)
    assert "needs more insertion than the instrument allows at s = 0.714285714" in result.reason
    assert "more than max_insertion = 300.000 mm" in result.reason


def test_a_short_excursion_between_samples_is_found() -> None:
    # Vertical circle (normal y: e1 = x, e2 = -z) whose top pokes 0.1 mm above the margin.
    circle = Circle((0.0, 0.0, -0.0149), 0.01, normal=(0.0, 1.0, 0.0))
    expected = (math.pi + math.asin(0.99)) / (2 * math.pi)
    for spacing in (5e-4, 0.05):  # also with a spacing far coarser than the excursion
        result = check_path(circle, max_insertion=0.3, spacing=spacing)
        assert not result.success
        assert result.first_bad_s == pytest.approx(expected, abs=1e-9)
    clear = Circle((0.0, 0.0, -0.0151), 0.01, normal=(0.0, 1.0, 0.0))
    assert check_path(clear, max_insertion=0.3, spacing=0.05).success


def test_the_reference_paths_fit_a_long_enough_instrument() -> None:
    assert check_path(reference_circle(), max_insertion=0.15).success
    deep = reference_helix(direction="deeper")
    result = check_path(deep, max_insertion=0.4)
    assert result.violation == "insertion"
    assert check_path(deep, max_insertion=0.47).success


def test_require_path_inside_raises_with_the_same_message() -> None:
    line = Line((0.0, 0.0, -0.05), (0.0, 0.0, 0.05))
    with pytest.raises(PathRejectedError, match=r"leaves the body at s = 0\.45"):
        require_path_inside(line, max_insertion=0.3)
    assert require_path_inside(rp3b_line(), max_insertion=0.2).success


def test_check_path_rejects_misuse() -> None:
    with pytest.raises(PathParameterError, match="max_insertion must be positive"):
        check_path(rp3b_line(), max_insertion=-1.0)
    with pytest.raises(PathParameterError, match=r"min_depth must lie in \[0, max_insertion"):
        check_path(rp3b_line(), max_insertion=0.2, min_depth=-0.001)


def test_a_path_hugging_a_limit_beyond_the_budget_is_not_certified() -> None:
    hugging = Line((0.0, 0.0, -0.0050001), (0.1, 0.0, -0.0050001))
    result = check_path(hugging, max_insertion=0.3, max_evaluations=10_000)
    assert not result.success
    assert result.violation == "uncertified"


# --- bad parameters ---------------------------------------------------------------------------


def test_bad_parameters_give_clear_messages() -> None:
    with pytest.raises(PathParameterError, match=r"radius must be positive \[m\], got -0\.1"):
        Circle((0, 0, -0.1), -0.1)
    with pytest.raises(PathParameterError, match="a line needs distinct end points"):
        Line((0, 0, -0.1), (0, 0, -0.1))
    with pytest.raises(PathParameterError, match=r"shape \(N, 3\) with N >= 4, got shape \(3, 3\)"):
        BSpline([(0, 0, -0.1), (0, 0.1, -0.1), (0.1, 0.1, -0.1)])
    with pytest.raises(NonFiniteError, match="center contains non-finite"):
        Circle((0, math.nan, -0.1), 0.1)
    with pytest.raises(NonFiniteError, match="radius must be finite, got nan"):
        Circle((0, 0, -0.1), math.nan)
    with pytest.raises(PathParameterError, match=r"sweep must be nonzero with \|sweep\| <= 2 pi"):
        Arc((0, 0, -0.1), 0.1, sweep=7.0)
    with pytest.raises(PathParameterError, match="sweep must be nonzero"):
        Arc((0, 0, -0.1), 0.1, sweep=0.0)
    with pytest.raises(PathParameterError, match="turns must be positive"):
        Helix((0, 0, -0.1), 0.1, pitch=0.01, turns=0)
    with pytest.raises(PathParameterError, match="normal must be a nonzero vector"):
        Circle((0, 0, -0.1), 0.1, normal=(0, 0, 0))
    with pytest.raises(PathParameterError, match="x_axis must not be parallel to the normal"):
        Circle((0, 0, -0.1), 0.1, x_axis=(0, 0, 3))
    with pytest.raises(ShapeError, match=r"p1 must have shape \(\.\.\., 3\)"):
        Line((0, 0), (0, 0, -0.1))
    with pytest.raises(PathParameterError, match="tangents must have the shape of points"):
        HermiteSpline(HERMITE_POINTS, HERMITE_TANGENTS[:2])
    with pytest.raises(PathParameterError, match="Hermite segment 1 has zero length"):
        HermiteSpline(
            [(0, 0, -0.1), (0, 0, -0.2), (0, 0, -0.2)], [(0, 0, -1), (0, 0, 0), (0, 0, 0)]
        )
    with pytest.raises(PathParameterError, match=r"P0\.\.P3 all coincide"):
        Bezier(*[(0, 0, -0.1)] * 4)
    with pytest.raises(PathParameterError, match=r"control points 1\.\.4 coincide"):
        BSpline([(0, 0, -0.2), (0, 0, -0.1), (0, 0, -0.1), (0, 0, -0.1), (0, 0, -0.1)])
    with pytest.raises(PathParameterError, match="length must be positive"):
        Line.from_direction((0, 0, -0.1), (0, 1, 0), 0.0)
    assert issubclass(PathParameterError, TrocarError)
    assert issubclass(PathParameterError, ValueError)


def test_bad_arguments_to_the_methods_are_refused() -> None:
    path = PATHS["bezier"]
    with pytest.raises(PathParameterError, match=r"s must lie in \[0, 1\]"):
        path.position(1.0 + 1e-12)
    with pytest.raises(NonFiniteError):
        path.tangent(math.nan)
    with pytest.raises(PathParameterError, match=r"distance must lie in \[0, length"):
        path.s_at_arc_length(-1e-3)
    with pytest.raises(PathParameterError, match="n must be an integer >= 2, got 1"):
        path.sample_by_arc_length(1)
    with pytest.raises(PathParameterError, match="n must be an integer >= 2"):
        path.sample_by_arc_length(True)
    with pytest.raises(PathParameterError, match="direction must be 'deeper' or 'shallower'"):
        reference_helix(direction="up")  # type: ignore[arg-type]


def test_line_from_direction() -> None:
    line = Line.from_direction((0.0, 0.0, -0.1), (0.0, 2.0, 0.0), 0.1)
    np.testing.assert_array_equal(line.position(1.0), [0.0, 0.1, -0.1])


# --- roll profile -----------------------------------------------------------------------------


def test_roll_profiles() -> None:
    s = np.array([0.0, 0.25, 0.5, 1.0])
    np.testing.assert_array_equal(RollProfile().roll(s), 0.0)
    assert RollProfile().kind == "constant"
    np.testing.assert_array_equal(RollProfile.constant(0.3).roll(s), 0.3)
    linear = RollProfile.linear(0.0, 2.0)
    assert linear.kind == "linear"
    np.testing.assert_allclose(linear.roll(s), 2.0 * s)
    np.testing.assert_allclose(linear.rate(s), 2.0)
    knots = RollProfile.piecewise([0.0, 0.5, 1.0], [0.0, 1.0, -1.0])
    assert knots.kind == "piecewise_linear"
    np.testing.assert_allclose(knots.roll([0.25, 0.5, 0.75]), [0.5, 1.0, 0.0])
    np.testing.assert_allclose(knots.rate([0.25, 0.5, 1.0]), [2.0, -4.0, -4.0])
    np.testing.assert_allclose(knots.reversed().roll(s), knots.roll(1.0 - s), atol=1e-15)
    assert knots.roll(np.full((2, 3), 0.5)).shape == (2, 3)
    assert json.loads(json.dumps(knots.describe()))["rolls"] == [0.0, 1.0, -1.0]


def test_roll_profile_rejects_bad_knots() -> None:
    with pytest.raises(PathParameterError, match=r"increase strictly from 0\.0 to 1\.0"):
        RollProfile((0.0, 0.5, 0.5, 1.0), (0.0, 1.0, 2.0, 3.0))
    with pytest.raises(PathParameterError, match=r"increase strictly from 0\.0 to 1\.0"):
        RollProfile((0.1, 1.0), (0.0, 1.0))
    with pytest.raises(PathParameterError, match="one roll per knot"):
        RollProfile((0.0, 1.0), (0.0,))
    with pytest.raises(NonFiniteError):
        RollProfile.linear(0.0, math.inf)


# --- properties -------------------------------------------------------------------------------

points = st.tuples(*[st.floats(-0.2, 0.2) for _ in range(3)])


@settings(max_examples=60, deadline=None)
@given(points, points)
def test_random_lines(p1: tuple[float, ...], p2: tuple[float, ...]) -> None:
    if math.dist(p1, p2) < 1e-6:
        return
    line = Line(p1, p2)
    assert np.array_equal(line.position(0.0), np.asarray(p1, dtype=float))
    assert np.array_equal(line.position(1.0), np.asarray(p2, dtype=float))
    assert line.length == math.dist(p1, p2)
    s = line.sample_by_arc_length(9)
    np.testing.assert_allclose(np.diff(line.arc_length(s)), line.length / 8, rtol=1e-12)
    np.testing.assert_allclose(line.tangent(0.3), np.subtract(p2, p1) / line.length, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(points, st.floats(1e-3, 0.2), vectors, st.floats(-10.0, 10.0))
def test_random_circles(
    center: tuple[float, ...], radius: float, normal: tuple[float, ...], phase: float
) -> None:
    circle = Circle(center, radius, normal=normal, phase=phase)
    assert np.array_equal(circle.position(1.0), circle.position(0.0))
    assert circle.length == 2 * math.pi * radius
    s = np.linspace(0.0, 1.0, 33)
    offset = circle.position(s) - np.asarray(center)
    np.testing.assert_allclose(np.linalg.norm(offset, axis=-1), radius, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(offset @ circle.normal, 0.0, atol=1e-15 * max(radius, 1.0))
    # Counter-clockwise about the normal.
    assert np.all(np.cross(offset, circle.derivative(s)) @ circle.normal > 0.0)
    np.testing.assert_allclose(circle.reversed().position(s), circle.position(1 - s), atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.lists(points, min_size=4, max_size=4))
def test_random_beziers(control: list[tuple[float, ...]]) -> None:
    P = np.asarray(control, dtype=float)
    if np.ptp(P, axis=0).max() < 1e-3:
        return
    bezier = Bezier(*P)
    assert np.array_equal(bezier.position(0.0), P[0])
    assert np.array_equal(bezier.position(1.0), P[3])
    for s in (0.1, 0.5, 0.77):
        np.testing.assert_allclose(bezier.position(s), de_casteljau(P, s), atol=1e-16)
    distance = np.linspace(0.0, bezier.length, 7)
    np.testing.assert_allclose(
        bezier.arc_length(bezier.s_at_arc_length(distance)), distance, rtol=0.0, atol=1e-12
    )
    assert bezier.length == pytest.approx(polyline_length(bezier, n=20_001), rel=1e-6)
    assert bezier.length <= np.linalg.norm(np.diff(P, axis=0), axis=1).sum() * (1 + 1e-12)
    assert bezier.length >= np.linalg.norm(P[3] - P[0]) * (1 - 1e-12)
