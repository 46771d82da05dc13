"""Simulation: the only package that imports mujoco.

``MUJOCO_GL`` defaults to ``egl`` (headless rendering through Mesa) before mujoco is imported;
set it to ``osmesa`` beforehand where EGL is unavailable.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from trocar.sim.kinematic import GroundTruth, KinematicReplay
from trocar.sim.scene import SceneModel

__all__ = ["GroundTruth", "KinematicReplay", "SceneModel"]
