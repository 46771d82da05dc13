"""Simulation: the only package that imports mujoco.

``MUJOCO_GL`` defaults to ``egl`` (headless rendering through Mesa) before mujoco is imported;
set it to ``osmesa`` beforehand where EGL is unavailable.

- :class:`SceneModel`, :class:`KinematicReplay`: the scene and kinematic mode.
- :class:`World`: the scene with physics at a 1 ms control period (torque-controlled arm,
  hand actuators, tactile cells, an instrument tracker).
- :class:`ArmDynamicsModel`: a controller's own dynamics model of arm and hand (and payload).
- :func:`track`, :func:`track_sampled`: run a joint trajectory on a world with a controller.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from trocar.sim.collision import CollisionChecker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.kinematic import GroundTruth, KinematicReplay
from trocar.sim.scene import SceneModel
from trocar.sim.tracking import TrackingResult, track, track_sampled
from trocar.sim.world import World

__all__ = [
    "ArmDynamicsModel",
    "CollisionChecker",
    "GroundTruth",
    "KinematicReplay",
    "SceneModel",
    "TrackingResult",
    "World",
    "track",
    "track_sampled",
]
