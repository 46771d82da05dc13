"""Simulation: the only package that imports mujoco.

``MUJOCO_GL`` defaults to ``egl`` (headless rendering through Mesa) before mujoco is imported,
or to ``osmesa`` where no EGL library is installed but OSMesa is; set it beforehand to choose.

- :class:`SceneModel`, :class:`KinematicReplay`: the scene and kinematic mode.
- :class:`World`: the scene with physics at a 1 ms control period (torque-controlled arm,
  hand actuators, tactile cells, an instrument tracker).
- :class:`ArmDynamicsModel`: a controller's own dynamics model of arm and hand (and payload).
- :func:`track`, :func:`track_sampled`: run a joint trajectory on a world with a controller.
- :class:`Renderer`, :class:`CameraModel`: offscreen images with their calibrated cameras.
"""

import ctypes.util
import os

if "MUJOCO_GL" not in os.environ:
    _osmesa_only = ctypes.util.find_library("EGL") is None and ctypes.util.find_library("OSMesa")
    os.environ["MUJOCO_GL"] = "osmesa" if _osmesa_only else "egl"

from trocar.sim.collision import CollisionChecker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.kinematic import GroundTruth, KinematicReplay
from trocar.sim.render import CameraModel, LookAt, Renderer, StereoPair
from trocar.sim.scene import SceneModel
from trocar.sim.tracking import TrackingResult, track, track_sampled
from trocar.sim.world import World

__all__ = [
    "ArmDynamicsModel",
    "CameraModel",
    "CollisionChecker",
    "GroundTruth",
    "KinematicReplay",
    "LookAt",
    "Renderer",
    "SceneModel",
    "StereoPair",
    "TrackingResult",
    "World",
    "track",
    "track_sampled",
]
