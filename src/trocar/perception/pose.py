"""Stereo pose of each instrument: ``X_WI`` from a calibrated pair of colour images.

For each instrument found and identified in both images (:func:`~trocar.perception.detect`):

1. the shaft axis: with the images (as :func:`estimate_instruments` calls it), where the planes
   of the two images' shaft lines meet (each line fitted robustly to the shaft's sub-pixel
   centre points, :func:`trocar.perception.line_groups.shaft_group`); without them, the robust
   3-D line through the triangulated centre-line points (:mod:`trocar.perception.stereo`);
   directed from the handle toward the tip;
2. the handle's code band (its centre is :data:`trocar.robots.instrument.P_I_CODE` in I, on the
   handle face whose normal is +y_I) fixes where along the axis the body origin lies and the roll
   about it (:mod:`trocar.perception.band_fit`): s along the axis and the roll theta minimise,
   in both images, the distance between the band blob's centre of mass and that of the band's
   projected outer face. Then ``z_I = a``, ``y_I = cos(theta) e1 + sin(theta) e2``,
   ``x_I = y_I x z_I``, and the origin is the axis point 0.075 m (the band centre's -z_I)
   toward the tip from the band's axis point;
3. with the images, that first pose is refined on all the evidence at once: the shaft's lines,
   the handle's top long edges (:mod:`trocar.perception.handle_edges`) and the band centres in
   both images (:mod:`trocar.perception.pose_fit`). The edges lie at the body origin, where the
   shaft's line is only extrapolated, and fix the depth there.

A band that shows less than :data:`MIN_BAND_FRACTION` of its predicted image area in either image
is partly hidden (by a finger, say): the instrument is then reported ``not_detected`` rather than
located from a shifted band centre.

The residual is the RMS distance of the shaft's points from their line [m] (refined: of the
image points from their image line, scaled to metres at the shaft's depth); the band's
reprojection error [px] at the final pose is reported too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.perception.band_fit import (
    BAND_CONVERGED,
    CODE_Z,
    Band,
    band_fit,
    quad_area,
)
from trocar.perception.camera import Calibration, project
from trocar.perception.detect import Detection2D, detect_instruments
from trocar.perception.fit_kernels import band_centroids, camera_map
from trocar.perception.line_groups import shaft_group
from trocar.perception.numeric import cross3
from trocar.perception.pose_fit import BAND_CORNERS_I, CONVERGED, refine
from trocar.perception.stereo import (
    axis_of_lines,
    centre_points,
    fit_line_3d,
    robust_line_2d,
    triangulate_centre_lines,
)
from trocar.robots import instrument

#: Least fraction of its predicted image area a band must show to locate the instrument.
MIN_BAND_FRACTION = 0.9
#: Largest RMS distance [px] between the band blobs' centres and the fitted band's.
MAX_BAND_PX = 2.0


@dataclass(frozen=True, eq=False)
class InstrumentEstimate:
    """The stereo estimate of one instrument.

    Attributes:
        name: Instrument name (``unidentified_k`` for an instrument without a code band).
        detected: Seen in both images.
        identified: Its code band was read in both images.
        reason: ``""`` on success, else ``"not_detected"`` or ``"not_identified"``.
        X_WI: Body pose in the world (4, 4) [m] (NaN when not estimated).
        residual_m: RMS distance of the shaft points from the fitted axis [m] (module docstring).
        reprojection_px: RMS reprojection error of the band centre in the two images [px].
        shaft_points: The triangulated shaft points (n, 3) [m] (none when the pose was refined
            on the images, which fits the image points themselves).
        left: The left image's detection (None: not seen).
        right: The right image's detection.
    """

    name: str
    detected: bool
    identified: bool
    reason: str
    X_WI: FloatArray = field(default_factory=lambda: np.full((4, 4), np.nan))
    residual_m: float = float("nan")
    reprojection_px: float = float("nan")
    shaft_points: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    left: Detection2D | None = None
    right: Detection2D | None = None

    @property
    def success(self) -> bool:
        """Whether a pose was estimated."""
        return self.reason == ""

    @property
    def position_m(self) -> FloatArray:
        """Origin of I in the world (3,) [m]."""
        return np.asarray(self.X_WI[:3, 3])

    @property
    def axis(self) -> FloatArray:
        """Unit shaft direction toward the tip in the world (3,)."""
        return np.asarray(self.X_WI[:3, 2])

    @property
    def roll_rad(self) -> float:
        """Roll about the shaft [rad], 0 for an instrument resting as in the scene.

        The angle about z_I from the world-up direction across the axis to y_I (the code band's
        face normal).
        """
        if not self.success:
            return float("nan")
        a, y = self.X_WI[:3, 2], self.X_WI[:3, 1]
        up = np.array([0.0, 0.0, 1.0]) - a[2] * a
        if np.linalg.norm(up) < 1e-9:
            return float("nan")
        up /= np.linalg.norm(up)
        return float(np.arctan2(np.cross(up, y) @ a, up @ y))

    @property
    def quaternion_wxyz(self) -> FloatArray:
        """Orientation of I in the world, unit quaternion (w, x, y, z)."""
        if not self.success:
            return np.full(4, np.nan)
        return np.asarray(quaternion_from_matrix(self.X_WI[:3, :3]))


def _band_rms(
    X: FloatArray, cams: tuple[Calibration, Calibration], uv: tuple[FloatArray, FloatArray]
) -> float:
    """RMS distance [px] in the two images between the band blobs' and the fitted band's centres."""
    corners = X[:3, :3] @ BAND_CORNERS_I.T
    P = corners.T + X[:3, 3]
    r = [band_centroids(P[None], *camera_map(c))[0] - u for c, u in zip(cams, uv, strict=True)]
    return float(np.sqrt(np.mean(np.square(r)) * 2))


def estimate_pose(
    name: str,
    left: Detection2D,
    right: Detection2D,
    left_camera: Calibration,
    right_camera: Calibration,
    *,
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None = None,
) -> InstrumentEstimate:
    """The pose of one instrument from its two detections (see the module docstring).

    With the two ``images``, the pose is then refined on the shaft's lines, the handle's long
    edges and the band centres together (:func:`trocar.perception.pose_fit.refine`).
    """
    base = InstrumentEstimate(name, True, True, "", left=left, right=right)
    if left.name is None or right.name is None:
        return InstrumentEstimate(name, True, False, "not_identified", left=left, right=right)
    if len(left.shaft_pixels) < 10 or len(right.shaft_pixels) < 10:
        return InstrumentEstimate(name, False, True, "not_detected", left=left, right=right)
    lp, rp = left.centre_points_px, right.centre_points_px
    if len(lp) < 10 or len(rp) < 10:
        lp = centre_points(left.shaft_pixels, left.shaft_point, left.shaft_dir)
        rp = centre_points(right.shaft_pixels, right.shaft_point, right.shaft_dir)
    cams = (left_camera, right_camera)
    gl, gr = (shaft_group(0, lp), shaft_group(1, rp)) if images is not None else (None, None)
    points = np.zeros((0, 3))
    if gl is not None and gr is not None:
        # The refinement's own reduced shaft lines (line_groups.line_group) give the first axis.
        p, a = axis_of_lines(
            left_camera,
            (gl.points.mean(axis=0), gl.points[1] - gl.points[0]),
            right_camera,
            (gr.points.mean(axis=0), gr.points[1] - gr.points[0]),
        )
    else:
        # Each image's centre line for the other's correspondences: the robust line through its
        # own sub-pixel points (the pixel mask's line is biased by its threshold, differently per
        # image; points where a neighbour's shaft runs close are dropped).
        *left_line, left_ok = robust_line_2d(lp)
        *right_line, right_ok = robust_line_2d(rp)
        points = triangulate_centre_lines(
            left_camera,
            right_camera,
            lp[left_ok],
            (left_line[0], left_line[1]),
            rp[right_ok],
            (right_line[0], right_line[1]),
        )
        line = fit_line_3d(points)
        p, a, residual = line.point, line.direction, line.residual_m
    uv = project(left_camera, np.stack([p, p + 0.05 * a]))
    if (uv[1] - uv[0]) @ left.shaft_dir < 0.0:
        a = -a
    band = Band(p, a)
    # A first estimate to be refined needs the band to 10 um only (pose_fit.CONVERGED).
    converged = BAND_CONVERGED if images is None else CONVERGED
    s, theta, rms = band_fit(cams, (left.code_px, right.code_px), band, converged=converged)
    if not np.isfinite(rms) or rms > MAX_BAND_PX:
        return InstrumentEstimate(name, False, True, "not_detected", left=left, right=right)
    corners = band.corners(np.array([[s, theta]]))[0]
    for camera, found in ((left_camera, left), (right_camera, right)):
        if found.code_area_px < MIN_BAND_FRACTION * quad_area(project(camera, corners)):
            # Part of the band is hidden (a finger, the image border): its centre is not the
            # band's, so neither is the position along the axis.
            return InstrumentEstimate(name, False, True, "not_detected", left=left, right=right)
    y = band.normal(theta)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([cross3(y, a), y, a])
    X[:3, 3] = p + (s - CODE_Z) * a
    if images is not None and gl is not None and gr is not None:
        fit = refine(
            X,
            images,
            cams,
            (gl, gr),
            (left.code_px, right.code_px),
            (left.code_area_px, right.code_area_px),
        )
        X, residual = fit.X_WI, fit.shaft_residual_m
        rms = _band_rms(X, cams, (left.code_px, right.code_px))
    return InstrumentEstimate(
        name,
        base.detected,
        base.identified,
        "",
        X_WI=X,
        residual_m=residual,
        reprojection_px=rms,
        shaft_points=points,
        left=left,
        right=right,
    )


def estimate_instruments(
    left_image: npt.NDArray[np.uint8],
    right_image: npt.NDArray[np.uint8],
    left_camera: Calibration,
    right_camera: Calibration,
    *,
    names: tuple[str, ...] = tuple(instrument.CODE_RGBA),
) -> dict[str, InstrumentEstimate]:
    """Detect, identify and locate every instrument in a stereo pair.

    Args:
        left_image: Left RGB image (H, W, 3) uint8.
        right_image: Right RGB image.
        left_camera: Left calibration.
        right_camera: Right calibration.
        names: The instruments to report (each gets an entry, ``not_detected`` if unseen).

    Returns:
        One estimate per name, then one per unidentified instrument seen in the left image
        (``unidentified_1`` ...), reason ``not_identified``.
    """
    left = detect_instruments(left_image)
    right = detect_instruments(right_image)
    out: dict[str, InstrumentEstimate] = {}
    by_name_r = {d.name: d for d in right if d.name is not None}
    for name in names:
        dl = next((d for d in left if d.name == name), None)
        dr = by_name_r.get(name)
        if dl is None or dr is None:
            out[name] = InstrumentEstimate(name, False, False, "not_detected", left=dl, right=dr)
            continue
        out[name] = estimate_pose(
            name, dl, dr, left_camera, right_camera, images=(left_image, right_image)
        )
    unknown = [d for d in left if d.name is None]
    for k, d in enumerate(unknown, start=1):
        key = f"unidentified_{k}"
        out[key] = InstrumentEstimate(key, True, False, "not_identified", left=d)
    return out


def perceive_pair(pair: object) -> dict[str, InstrumentEstimate]:
    """:func:`estimate_instruments` of a stereo pair.

    Args:
        pair: Any object with ``left``, ``right``, ``left_camera`` and ``right_camera``
            attributes (for example ``trocar.sim.render.StereoPair``).
    """
    return estimate_instruments(
        getattr(pair, "left"),  # noqa: B009 (any stereo-pair-like object)
        getattr(pair, "right"),  # noqa: B009
        getattr(pair, "left_camera"),  # noqa: B009
        getattr(pair, "right_camera"),  # noqa: B009
    )


__all__ = ["InstrumentEstimate", "estimate_instruments", "estimate_pose", "perceive_pair"]
