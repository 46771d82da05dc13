"""The operating-room scene as a MuJoCo model with name-based access to what trocar needs."""

from __future__ import annotations

import mujoco
import numpy as np

from trocar.errors import ModelError, UnknownNameError
from trocar.geometry.arrays import FloatArray
from trocar.robots import asset_path, iiwa14, instrument, scene


class SceneModel:
    """Owns the MjModel and MjData of the OR scene (arm, hand, instruments, table, phantom).

    Args:
        instrument_name: Which instrument the task uses (``instrument_1`` .. ``instrument_4``).

    Raises:
        ModelError: The scene does not compile.
        UnknownNameError: ``instrument_name`` is not in the scene.
    """

    def __init__(self, instrument_name: str = "instrument_1") -> None:
        """Load the scene and resolve joint, body and site indices."""
        try:
            self.model = mujoco.MjModel.from_xml_path(str(asset_path("scene")))
        except ValueError as error:
            raise ModelError(f"the scene model does not compile: {error}") from error
        self.data = mujoco.MjData(self.model)
        if instrument_name not in scene.INSTRUMENT_NAMES:
            allowed = ", ".join(scene.INSTRUMENT_NAMES)
            raise UnknownNameError(f"unknown instrument {instrument_name!r}; allowed: {allowed}")
        self.instrument_name = instrument_name
        self.arm_qpos = np.array(
            [self.model.joint(name).qposadr[0] for name in iiwa14.JOINT_NAMES], dtype=np.int64
        )
        body = self.model.body(instrument_name)
        free = self.model.joint(int(body.jntadr[0]))
        self.instrument_qpos = int(free.qposadr[0])
        self.flange_site = self.model.site(iiwa14.FLANGE_SITE).id
        self.tip_site = self.model.site(f"{instrument_name}_tip").id
        self.axis_site = self.model.site(f"{instrument_name}_axis").id
        self.base_body = self.model.body("iiwa_base").id

    def forward(self) -> None:
        """Recompute everything derived from the current state (poses, sites, cameras)."""
        mujoco.mj_forward(self.model, self.data)

    def fulcrum(self, port: str) -> FloatArray:
        """True trocar point of a port (the ``fulcrum_<port>`` site) in the world [m], (3,)."""
        if port not in scene.PORT_NAMES:
            raise UnknownNameError(f"unknown port {port!r}; allowed: {', '.join(scene.PORT_NAMES)}")
        mujoco.mj_kinematics(self.model, self.data)
        return np.array(self.data.site(f"fulcrum_{port}").xpos)

    def fulcrum_pose(self, port: str) -> FloatArray:
        """Pose ``X_WF`` of a port's fulcrum site (4, 4)."""
        mujoco.mj_kinematics(self.model, self.data)
        site = self.data.site(f"fulcrum_{port}")
        X = np.eye(4)
        X[:3, :3] = site.xmat.reshape(3, 3)
        X[:3, 3] = site.xpos
        return X

    @property
    def X_WB(self) -> FloatArray:
        """Pose of the robot base in the world (4, 4)."""
        mujoco.mj_kinematics(self.model, self.data)
        X = np.eye(4)
        X[:3, :3] = self.data.xmat[self.base_body].reshape(3, 3)
        X[:3, 3] = self.data.xpos[self.base_body]
        return X


#: Instrument tip in the instrument body frame [m].
P_INSTRUMENT_TIP = instrument.P_IT
