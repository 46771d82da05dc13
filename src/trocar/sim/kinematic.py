"""Kinematic replay: joint trajectories played on the MuJoCo scene, without dynamics.

The instrument is placed rigidly in the hand as the scenario's grasp says, and every metric is
read back from the scene model itself: the instrument's tip and axis sites, the flange site and
the port's fulcrum site. These are computed by MuJoCo's kinematics from the MJCF, independently of
trocar's own forward kinematics that the planner used.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.se3 import invert_pose, translation
from trocar.sim.scene import P_INSTRUMENT_TIP, SceneModel


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """What the scene model says about each sample (world frame, SI units).

    Attributes:
        tip: Instrument tip positions (n, 3) [m].
        axis: Unit shaft directions toward the tip (n, 3).
        flange: Flange origins (n, 3) [m].
        R_WT: Instrument axis frames (n, 3, 3), third column along the shaft.
    """

    tip: FloatArray
    axis: FloatArray
    flange: FloatArray
    R_WT: FloatArray


class KinematicReplay:
    """Plays joint configurations on the scene with the instrument held as ``X_ET``.

    Args:
        scene: The scene model (its MjData is overwritten).
        X_ET: The grasp: tip frame in the flange frame (4, 4), z along the shaft toward the tip.
    """

    def __init__(self, scene: SceneModel, X_ET: npt.ArrayLike) -> None:
        """Store the scene and the flange-to-instrument-body transform."""
        self.scene = scene
        X_ET_arr = as_float_array(X_ET, "X_ET", trailing=(4, 4))
        # Instrument body frame I in the flange frame: the tip frame shares the body's axes and
        # sits at the body's tip point.
        self.X_EI = X_ET_arr @ invert_pose(translation(P_INSTRUMENT_TIP))

    def replay(self, q: npt.ArrayLike) -> GroundTruth:
        """Ground truth for joint configurations q (n, 7) [rad]."""
        q_arr = as_float_array(q, "q", trailing=(7,)).reshape(-1, 7)
        model, data = self.scene.model, self.scene.data
        n = q_arr.shape[0]
        tip = np.empty((n, 3))
        axis = np.empty((n, 3))
        flange = np.empty((n, 3))
        R_WT = np.empty((n, 3, 3))
        X_WE = np.eye(4)
        quat = np.empty(4)
        addr = self.scene.instrument_qpos
        for k in range(n):
            data.qpos[self.scene.arm_qpos] = q_arr[k]
            mujoco.mj_kinematics(model, data)
            X_WE[:3, :3] = data.site_xmat[self.scene.flange_site].reshape(3, 3)
            X_WE[:3, 3] = data.site_xpos[self.scene.flange_site]
            X_WI = X_WE @ self.X_EI
            mujoco.mju_mat2Quat(quat, X_WI[:3, :3].ravel())
            data.qpos[addr : addr + 3] = X_WI[:3, 3]
            data.qpos[addr + 3 : addr + 7] = quat
            mujoco.mj_kinematics(model, data)
            tip[k] = data.site_xpos[self.scene.tip_site]
            R = data.site_xmat[self.scene.axis_site].reshape(3, 3)
            axis[k] = R[:, 2]
            R_WT[k] = R
            flange[k] = X_WE[:3, 3]
        return GroundTruth(tip=tip, axis=axis, flange=flange, R_WT=R_WT)
