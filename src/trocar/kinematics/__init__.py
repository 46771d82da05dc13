"""Kinematics of the KUKA LBR iiwa 14 and the Barrett BH8-282 fingers (numpy, batched).

- :func:`fk`, :func:`joint_frames`, :func:`jacobian`, :func:`manipulability`,
  :func:`dexterity`: forward side.
- :func:`ik`: closed-form IK, all 8 global configurations for an arm angle psi;
  :func:`ik_configuration`: one configuration only.
- :func:`arm_angle`, :func:`psi_feasible`: the redundancy parameter and its joint-limit-feasible
  intervals.
- :func:`elbow_up`, :func:`elbow_distance`, :func:`elbow_angle`: the paper's elbow-up tests.
- :func:`finger_fk`, :func:`finger_ik`: Barrett BH8-282 finger kinematics.
"""

from trocar.kinematics.barrett import finger_fk, finger_ik
from trocar.kinematics.differential import (
    dexterity,
    jacobian,
    joint_limit_measure,
    manipulability,
)
from trocar.kinematics.elbow import elbow_angle, elbow_distance, elbow_up
from trocar.kinematics.feasibility import psi_feasible
from trocar.kinematics.forward import fk, joint_frames
from trocar.kinematics.inverse import IKSolution, ik, ik_configuration
from trocar.kinematics.redundancy import GLOBAL_CONFIGURATIONS, arm_angle

__all__ = [
    "GLOBAL_CONFIGURATIONS",
    "IKSolution",
    "arm_angle",
    "dexterity",
    "elbow_angle",
    "elbow_distance",
    "elbow_up",
    "finger_fk",
    "finger_ik",
    "fk",
    "ik",
    "ik_configuration",
    "jacobian",
    "joint_frames",
    "joint_limit_measure",
    "manipulability",
    "psi_feasible",
    "warm_up",
]


def warm_up() -> float:
    """Load (or compile) every compiled kernel once, so later timings measure only the work.

    Returns:
        The time it took [s]: a few seconds on first use after installation (compilation,
        cached on disk), about 0.2 s afterwards (loading the cache).
    """
    import time

    import numpy as np

    start = time.perf_counter()
    q = np.full((1, 7), 0.3)
    X = fk(q)
    ik(X, np.zeros(1))
    arm_angle(q)
    dexterity(q)
    jacobian(q)
    joint_frames(q)
    return time.perf_counter() - start
