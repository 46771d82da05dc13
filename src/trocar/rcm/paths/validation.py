"""Is a tip path feasible for the port: inside the body and within the instrument's insertion?

Two limits on every tip point ``p(s)`` in {F} [m]:

- inside the body: ``z(s) < -min_depth`` (the tip must stay ``min_depth`` below the port
  plane z = 0; ``z >= -min_depth`` offends);
- insertion: ``|p(s)| <= max_insertion`` (the shaft length from the fulcrum to the tip).

Both margins ``-(z + min_depth)`` and ``max_insertion - |p|`` are 1-Lipschitz in position and
the position is 1-Lipschitz in arc length, so their minimum ``m`` obeys
``m >= (m_a + m_b - (l_b - l_a)) / 2`` on any piece between two evaluated points a, b. The check
samples the path every ``spacing`` of arc length, certifies the pieces where that bound is
positive, bisects the others (in s) until they are certified or shorter than ``tolerance`` of arc
(where the limits can be exceeded by at most ``tolerance / 2``), and stops early after the first
offending point. A bisection to ``1e-12`` in s between the last good and the first bad point
then gives the first offending s. The result is rigorous up to ``tolerance / 2`` and the
arc-length accuracy (about 1e-12 m); a path that hugs a limit so closely that more than
``max_evaluations`` points would be needed is rejected as not certified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from trocar.geometry.arrays import BoolArray, FloatArray
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.errors import PathParameterError, PathRejectedError, as_positive, as_scalar

Violation = Literal["port_plane", "insertion", "uncertified"]
_BISECTION_STEPS = 80
_S_RESOLUTION = 1e-12


@dataclass(frozen=True)
class PathCheck:
    """Outcome of :func:`check_path`.

    Attributes:
        success: The whole path satisfies both limits.
        reason: Empty on success, else the message (first offending s, point in mm, limit).
        first_bad_s: First offending parameter (to 1e-12), None on success.
        first_bad_point: Tip position at ``first_bad_s`` in {F} [m], None on success.
        violation: Which limit: ``"port_plane"``, ``"insertion"``, or ``"uncertified"``.
    """

    success: bool
    reason: str = ""
    first_bad_s: float | None = None
    first_bad_point: tuple[float, float, float] | None = None
    violation: Violation | None = None


class _Limits:
    """The two margins of one check."""

    def __init__(self, path: TipPath, max_insertion: float, min_depth: float) -> None:
        self.path, self.max_insertion, self.min_depth = path, max_insertion, min_depth

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Margin m [m], bad-plane and bad-insertion flags at ``s``."""
        p = self.path.position(s)
        plane = -(p[..., 2] + self.min_depth)
        insertion = self.max_insertion - np.linalg.norm(p, axis=-1)
        return np.minimum(plane, insertion), np.asarray(plane <= 0.0), np.asarray(insertion < 0.0)

    def bad(self, s: float) -> bool:
        _, plane, insertion = self.evaluate(np.asarray(s))
        return bool(plane | insertion)

    def failure(self, s: float, violation: Violation) -> PathCheck:
        p = self.path.position(s)
        x, y, z = (float(v) for v in p)
        where = f"({x * 1e3:.3f}, {y * 1e3:.3f}, {z * 1e3:.3f}) mm"
        kind = self.path.kind
        if violation == "port_plane":
            reason = (
                f"{kind} path leaves the body at s = {s:.9f}: tip point {where} is at or above "
                f"z = {-self.min_depth * 1e3:.3f} mm (port plane z = 0 with margin min_depth = "
                f"{self.min_depth * 1e3:.3f} mm); the tip must stay below it"
            )
        elif violation == "insertion":
            reason = (
                f"{kind} path needs more insertion than the instrument allows at s = {s:.9f}: "
                f"tip point {where} is {math.hypot(x, y, z) * 1e3:.3f} mm from the fulcrum, "
                f"more than max_insertion = {self.max_insertion * 1e3:.3f} mm"
            )
        else:
            reason = (
                f"{kind} path could not be certified from s = {s:.9f} (tip point {where}): it "
                "runs too close to a limit over too long a stretch; move it away from the "
                "limit or raise max_evaluations"
            )
        return PathCheck(False, reason, s, (x, y, z), violation)


def check_path(
    path: TipPath,
    *,
    max_insertion: float,
    min_depth: float = 0.005,
    spacing: float = 5e-4,
    tolerance: float = 1e-9,
    max_evaluations: int = 2_000_000,
) -> PathCheck:
    """Check that the tip stays inside the body and within the insertable length.

    Args:
        path: The tip path in {F}.
        max_insertion: Largest distance ``|p|`` from the fulcrum to the tip [m] (insertable
            shaft length), > min_depth.
        min_depth: Margin below the port plane [m], >= 0: the tip must have z < -min_depth.
        spacing: Initial sampling step in arc length [m], > 0.
        tolerance: Arc length [m] below which a piece is not bisected further, > 0.
        max_evaluations: Budget of evaluated points before giving up as "uncertified".

    Returns:
        The result; on failure ``first_bad_s`` is the first offending s to 1e-12.

    Raises:
        PathParameterError: a limit or option is out of range.
    """
    limit = as_positive(max_insertion, "max_insertion", "m")
    margin = as_scalar(min_depth, "min_depth")
    if margin < 0.0 or margin >= limit:
        raise PathParameterError(
            f"min_depth must lie in [0, max_insertion = {limit}) [m], got {margin}"
        )
    step = as_positive(spacing, "spacing", "m")
    resolution = as_positive(tolerance, "tolerance", "m")
    limits = _Limits(path, limit, margin)
    n = max(2, math.ceil(path.length / step) + 1)
    s = path.sample_by_arc_length(n)
    ell = np.linspace(0.0, path.length, n)
    m, plane, insertion = limits.evaluate(s)
    bad = plane | insertion
    first_bad = float(s[bad][0]) if np.any(bad) else math.inf
    evaluated = [s[~bad]]
    sa, sb, la, lb, ma, mb = s[:-1], s[1:], ell[:-1], ell[1:], m[:-1], m[1:]
    budget = max_evaluations - n
    while sa.size:
        open_ = (sa < first_bad) & (ma + mb - (lb - la) <= 0.0) & (lb - la > resolution)
        sa, sb, la, lb, ma, mb = (v[open_] for v in (sa, sb, la, lb, ma, mb))
        if sa.size == 0:
            break
        if sa.size > budget:
            return limits.failure(float(sa[0]), "uncertified")
        budget -= sa.size
        sm = 0.5 * (sa + sb)
        lm = path.arc_length(sm)
        mm, plane, insertion = limits.evaluate(sm)
        bad = plane | insertion
        if np.any(bad):
            first_bad = min(first_bad, float(sm[bad][0]))
        evaluated.append(sm[~bad])
        sa, sb = np.concatenate([sa, sm]), np.concatenate([sm, sb])
        la, lb = np.concatenate([la, lm]), np.concatenate([lm, lb])
        ma, mb = np.concatenate([ma, mm]), np.concatenate([mm, mb])
    if math.isinf(first_bad):
        return PathCheck(True)
    if first_bad == 0.0:
        return limits.failure(0.0, _which(limits, 0.0))
    good = np.concatenate(evaluated)
    lo, hi = float(good[good < first_bad].max()), first_bad
    for _ in range(_BISECTION_STEPS):
        if hi - lo <= _S_RESOLUTION:
            break
        mid = 0.5 * (lo + hi)
        if limits.bad(mid):
            hi = mid
        else:
            lo = mid
    return limits.failure(hi, _which(limits, hi))


def _which(limits: _Limits, s: float) -> Violation:
    _, plane, _ = limits.evaluate(np.asarray(s))
    return "port_plane" if bool(plane) else "insertion"


def require_path_inside(
    path: TipPath,
    *,
    max_insertion: float,
    min_depth: float = 0.005,
    spacing: float = 5e-4,
    tolerance: float = 1e-9,
) -> PathCheck:
    """Like :func:`check_path`, but raise when the path is rejected (for construction time).

    Returns:
        The successful check.

    Raises:
        PathRejectedError: the path leaves the body, needs too much insertion, or could not be
            certified; the message names the first offending s and point.
        PathParameterError: a limit or option is out of range.
    """
    result = check_path(
        path,
        max_insertion=max_insertion,
        min_depth=min_depth,
        spacing=spacing,
        tolerance=tolerance,
    )
    if not result.success:
        raise PathRejectedError(result.reason)
    return result
