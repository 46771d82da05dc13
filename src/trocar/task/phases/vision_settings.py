"""The vision pick's settings: its servo's heights, time limit and gains, and small helpers."""

from __future__ import annotations

from typing import Any

from trocar.control.ibvs import IbvsGains
from trocar.planning.grasp import GraspGeometry

#: Height of the servo's goal view above the pregrasp [m]: from the pregrasp itself the handle's
#: back edge is 15 px from the image border, a few millimetres of scan error put it outside.
SERVO_VIEW_RISE_M = 0.05
#: Height of the servo's start above its goal view [m].
APPROACH_RISE_M = 0.10
#: Simulated time the servo may take before it is declared not converged [s].
SERVO_TIMEOUT_S = 6.0
#: The IBVS gains of the pick.
SERVO_GAINS = IbvsGains(kp=4.0, ki=0.0, kd=0.0, v_max=0.25, w_max=1.0)


def servo_size(width: int, height: int, scale: float) -> tuple[int, int]:
    """The servo frames' (width, height) [px]: the full size times ``scale``, rounded."""
    return max(1, round(width * scale)), max(1, round(height * scale))


def above(rise: float) -> GraspGeometry:
    """The grasp geometry with its pregrasp ``rise`` [m] higher."""
    g = GraspGeometry()
    return GraspGeometry(pregrasp_height=g.pregrasp_height + rise)


def perception_reason(estimates: dict[str, Any]) -> str:
    """Why the named instrument has no estimate.

    ``not_identified`` when an instrument without a readable code is in view (it may be the one),
    else ``not_detected``.
    """
    unread = any(getattr(e, "reason", "") == "not_identified" for e in estimates.values())
    return "not_identified" if unread else "not_detected"


__all__ = [
    "APPROACH_RISE_M",
    "SERVO_GAINS",
    "SERVO_TIMEOUT_S",
    "SERVO_VIEW_RISE_M",
    "above",
    "perception_reason",
    "servo_size",
]
