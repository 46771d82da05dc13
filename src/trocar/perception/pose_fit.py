"""An instrument's pose fitted on all its image evidence at once: lines and the code band.

The first estimate (:mod:`trocar.perception.pose`) takes the shaft's axis from the shaft alone and
then the band for the position along it and the roll. The shaft's two images are thin lines whose
sub-pixel edges carry small biases that vary along them (the anti-aliasing quantises the coverage
of an edge in steps of a sample, and at some slopes the errors do not average out over the rows);
the 4 cm stereo baseline magnifies their left-right difference in depth (about 18 mm per pixel of
disparity at 0.8 m), and the body origin, at the handle's end of the shaft, lies beyond the shaft
points, so that a bias in the line's slope grows on the way there. The handle's long edges
(:mod:`trocar.perception.handle_edges`) are lines too, with other sub-pixel phases, and they lie
at the origin; the band's centre of mass is a precise point there as well.

The refinement minimises, over the pose ``X_WI`` (Gauss-Newton on a rotation about the origin
and a translation, from the first estimate), in both images:

- for each line group (the shaft's centre points, each long edge's points): the distances [px]
  of its points from the projection of its 3-D line (the axis; the edge at its offset in I).
  Each group is first reduced to its robust total-least-squares line
  (:func:`trocar.perception.line_groups.line_group`, which drops outlying points): the two points
  of that line at plus and minus the RMS spread of the points along it, weighted by
  ``sqrt(n / 2)``, give the same sum of squares as the n points to first order;
- the band's centre of mass against the centroid of its projected outer face, in units of its
  expected precision: a blob's centre of mass, with boundary pixels in or out by half a pixel at
  random, scatters by about ``(18 sqrt(A))^(-1/2)`` px for a square of area A [px]; the point
  residuals are in units of their own pooled scatter about their lines.

The group that disagrees most with the fit, if by more than :data:`MAX_GROUP_PX` on average (an
edge read on a neighbour, say), is dropped and the fit redone, at most :data:`MAX_DROPPED` times.
When the equations are singular the first estimate is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.perception.camera import Calibration
from trocar.perception.fit_kernels import camera_map, view_distances
from trocar.perception.handle_edges import HZ, handle_edges
from trocar.perception.line_groups import AXIS_REACH, LineGroup, line_group
from trocar.robots import instrument

#: Largest mean distance [px] of a group's two points from its predicted line after the fit, and
#: the most groups dropped for it (the worst one at a time).
MAX_GROUP_PX = 0.5
MAX_DROPPED = 2
#: Floor of the points' pooled scatter [px]: 8-bit colours read an edge to about 1/100 px.
MIN_SCATTER_PX = 0.01
#: Gauss-Newton iterations and the finite-difference step [rad, m].
ITERATIONS = 8
STEP = 1e-6
#: The largest step [rad, m] at which the iterations stop: 10 um, a tenth of the errors it
#: corrects; Gauss-Newton's next step from there is some nanometres.
CONVERGED = 1e-5
#: The band's outer-face corners in I (4, 3) [m], in order around the face.
BAND_CORNERS_I = np.asarray(instrument.P_I_CODE, dtype=float) + np.array(
    [
        [sx * float(instrument.CODE_HALF_SIZE[0]), 0.0, sz * float(instrument.CODE_HALF_SIZE[2])]
        for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
)


def _poses(X: FloatArray, deltas: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rotations (B, 3, 3) and origins (B, 3) of X moved by deltas (B, 6) = (omega, v)."""
    w = deltas[:, :3]
    theta = np.linalg.norm(w, axis=1)
    K = np.zeros((len(w), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    K -= K.transpose(0, 2, 1)
    safe = np.where(theta < 1e-12, 1.0, theta)
    a = np.where(theta < 1e-12, 1.0, np.sin(safe) / safe)
    b = np.where(theta < 1e-12, 0.5, (1.0 - np.cos(safe)) / safe**2)
    E = np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
    return E @ X[:3, :3], X[:3, 3] + deltas[:, 3:]


#: The finite-difference probes of :func:`_solve`: the pose itself, then STEP about and along
#: each world axis (the rotations (7, 3, 3) that turn X's, the shifts (7, 3) of its origin).
_PROBES = np.vstack([np.zeros(6), STEP * np.eye(6)])
_PROBE_TURNS, _PROBE_SHIFTS = _poses(np.eye(4), _PROBES)


class _View:
    """One image's share of the problem: its groups' 3-D points and the band's, projected at once.

    A world point P maps to the homogeneous pixel ``M P + m`` (``M = K R_WC^T``,
    ``m = -M p_WC``); a pose (R, p) maps a point of I to the world as ``R P_I + p``.
    """

    def __init__(
        self, camera: Calibration, groups: list[LineGroup], band: FloatArray, weight: float
    ) -> None:
        self.M, self.m = camera_map(camera)
        self.n = len(groups)
        ends = [np.stack([g.start_I, g.end_I]) for g in groups]
        self.points_I = np.vstack([*ends, BAND_CORNERS_I]) if ends else BAND_CORNERS_I
        self.seen = np.array([g.points for g in groups], dtype=float).reshape(self.n, 2, 2)
        self.weights = np.array([g.weight for g in groups])
        self.band, self.band_weight = np.asarray(band, dtype=float), weight

    def distances(self, R: FloatArray, p: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The groups' signed distances (B, n, 2) [px] and the band centroid's offset (B, 2)."""
        return view_distances(
            self.M,
            self.m,
            self.points_I,
            self.seen,
            self.band,
            np.ascontiguousarray(R),
            np.ascontiguousarray(p),
        )


class _Problem:
    """The stacked residuals of the module docstring for a batch of poses."""

    def __init__(
        self,
        cameras: tuple[Calibration, Calibration],
        groups: list[LineGroup],
        bands: tuple[FloatArray, FloatArray],
        band_weights: tuple[float, float],
    ) -> None:
        self.groups = groups
        self.views = [
            _View(camera, [g for g in groups if g.camera == k], bands[k], band_weights[k])
            for k, camera in enumerate(cameras)
        ]

    def line_distances(self, R: FloatArray, p: FloatArray) -> FloatArray:
        """Signed distances (B, G, 2) [px] of the groups' points from their predicted lines.

        The groups in the order of :attr:`groups`.
        """
        parts = [view.distances(R, p)[0] for view in self.views]
        order = np.argsort([g.camera for g in self.groups], kind="stable")
        out = np.empty((len(R), len(self.groups), 2))
        out[:, order] = np.concatenate(parts, axis=1)
        return out

    def residuals(self, R: FloatArray, p: FloatArray) -> FloatArray:
        """Stacked weighted residuals (B, M)."""
        parts = []
        for view in self.views:
            lines, band = view.distances(R, p)
            parts.append((lines * view.weights[None, :, None]).reshape(len(R), -1))
            parts.append(view.band_weight * band)
        return np.concatenate(parts, axis=1)


def _solve(X0: FloatArray, problem: _Problem) -> FloatArray | None:
    """Gauss-Newton from X0 (None when the normal equations are singular or the step not finite)."""
    X = np.array(X0, dtype=float)
    for _ in range(ITERATIONS):
        r = problem.residuals(_PROBE_TURNS @ X[:3, :3], X[:3, 3] + _PROBE_SHIFTS)
        J = (r[1:] - r[0]).T / STEP
        try:
            step = np.linalg.solve(J.T @ J, -(J.T @ r[0]))
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        R, p = _poses(X, step[None])
        X[:3, :3], X[:3, 3] = R[0], p[0]
        if np.max(np.abs(step)) < CONVERGED:
            break
    return X


def refine_pose(
    X0: FloatArray,
    cameras: tuple[Calibration, Calibration],
    groups: list[LineGroup],
    bands: tuple[FloatArray, FloatArray],
    band_areas_px: tuple[float, float],
) -> tuple[FloatArray, int]:
    """The pose that fits the line groups and the band centres best (module docstring).

    Args:
        X0: The first estimate of ``X_WI`` (4, 4).
        cameras: The left and right calibrations.
        groups: The line groups (:func:`line_group`) of both images.
        bands: The band blob's centre of mass in each image (2,) [px].
        band_areas_px: The band blob's area in each image [px].

    Returns:
        The refined ``X_WI`` and the number of groups it used; ``X0`` and 0 when the groups do
        not hold a line of each image.
    """
    X = np.array(X0, dtype=float)
    for attempt in range(MAX_DROPPED + 1):
        if {g.camera for g in groups} != {0, 1}:
            return np.array(X0, dtype=float), 0
        pooled = float(np.sqrt(np.mean([g.scatter_px**2 for g in groups])))
        scatter = max(pooled, MIN_SCATTER_PX)
        weights = tuple(scatter * np.sqrt(18.0 * np.sqrt(a)) for a in band_areas_px)
        problem = _Problem(cameras, groups, bands, (weights[0], weights[1]))
        solved = _solve(X0, problem)
        if solved is None:
            return np.array(X0, dtype=float), 0
        X = solved
        off = np.abs(problem.line_distances(X[None, :3, :3], X[None, :3, 3])[0]).mean(axis=1)
        worst = int(np.argmax(off))
        if off[worst] <= MAX_GROUP_PX or attempt == MAX_DROPPED:
            break
        groups = groups[:worst] + groups[worst + 1 :]
    return X, len(groups)


@dataclass(frozen=True)
class Refined:
    """The result of :func:`refine`.

    Attributes:
        X_WI: The refined pose (4, 4) (the first estimate when the refinement could not run).
        groups: The line groups it used (0: not refined).
        shaft_residual_m: RMS distance of the shaft's centre points from their own image lines
            in the two images, scaled to metres at the shaft's depth [m].
    """

    X_WI: FloatArray
    groups: int
    shaft_residual_m: float


def refine(
    X0: FloatArray,
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]],
    cameras: tuple[Calibration, Calibration],
    shafts: tuple[LineGroup, LineGroup],
    bands: tuple[FloatArray, FloatArray],
    band_areas_px: tuple[float, float],
) -> Refined:
    """:func:`refine_pose` on the shaft's lines and the handle's long edges read near X0.

    Args:
        X0: The first estimate of ``X_WI`` (4, 4).
        images: The left and right RGB images.
        cameras: Their calibrations.
        shafts: The shaft's line group in each image
            (:func:`trocar.perception.line_groups.shaft_group`).
        bands: The band blob's centre of mass in each image (2,) [px].
        band_areas_px: The band blob's area in each image [px].
    """
    groups: list[LineGroup | None] = []
    scatter = []
    for k, (image, camera) in enumerate(zip(images, cameras, strict=True)):
        shaft = shafts[k]
        mid = X0[:3, 3] + X0[:3, 2] * AXIS_REACH / 2
        depth = float(np.linalg.norm(mid - camera.X_WC[:3, 3]))
        scatter.append(shaft.scatter_px * depth / float(camera.K[0, 0]))
        groups.append(shaft)
        for edge in handle_edges(image, camera, X0):
            ox, oy = edge.offset_I
            ends = np.array([[ox, oy, -2.0 * HZ], [ox, oy, 0.0]])
            groups.append(line_group(k, ends[0], ends[1], edge.points))
    X, used = refine_pose(X0, cameras, [g for g in groups if g is not None], bands, band_areas_px)
    residual = float(np.sqrt(np.mean(np.square(scatter)))) if scatter else float("nan")
    return Refined(X, used, residual)


__all__ = [
    "BAND_CORNERS_I",
    "MAX_GROUP_PX",
    "Refined",
    "refine",
    "refine_pose",
]
