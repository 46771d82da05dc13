"""Perception: colour images and camera calibrations in, estimates out (numpy and OpenCV only).

Never imports the simulator: a camera is any :class:`Calibration` (``K``, ``X_WC``, size), which
``trocar.sim.render.CameraModel`` satisfies.

- :func:`detect_instruments`: every instrument in one image, identified by its handle's code band.
- :func:`growing_circle`, :func:`fast_grasp_points`: grasp points by the paper's growing circle.
- :func:`estimate_instruments`, :func:`perceive_pair`: stereo pose ``X_WI`` of each instrument.
- :func:`estimate_ports`: the trocar port openings' 3-D centres and axes.
- :func:`triangulate`, :func:`fit_line_3d`: two-view geometry.
"""

from trocar.perception.camera import Calibration, PinholeCamera, project, triangulate
from trocar.perception.detect import Detection2D, detect_instruments
from trocar.perception.grasp_points import GraspPoints, fast_grasp_points, growing_circle
from trocar.perception.pose import (
    InstrumentEstimate,
    estimate_instruments,
    estimate_pose,
    perceive_pair,
)
from trocar.perception.stereo import Line3D, fit_line_3d

__all__ = [
    "Calibration",
    "Detection2D",
    "GraspPoints",
    "InstrumentEstimate",
    "Line3D",
    "PinholeCamera",
    "detect_instruments",
    "estimate_instruments",
    "estimate_pose",
    "fast_grasp_points",
    "fit_line_3d",
    "growing_circle",
    "perceive_pair",
    "project",
    "triangulate",
]
