"""Where the instruments lie: placing the instruments' free bodies, reading their true poses.

:func:`place_instruments` puts every instrument of a :class:`~trocar.sim.world.World` at its pose
at once and lets them settle on the table with the arm pinned (so that the settled poses become
the world's rest state, as :meth:`~trocar.sim.world.World.place_instrument` does for one).
:func:`place_in_data` does it on a bare model/data without physics (for rendering and tests:
the poses are then exactly the given ones).
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError, UnknownNameError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.robots import scene
from trocar.sim.world import SETTLE_TIME, World


def _qpos_address(model: mujoco.MjModel, name: str) -> int:
    if name not in scene.INSTRUMENT_NAMES:
        allowed = ", ".join(scene.INSTRUMENT_NAMES)
        raise UnknownNameError(f"unknown instrument {name!r}; allowed: {allowed}")
    return int(model.jnt_qposadr[model.body(name).jntadr[0]])


def place_in_data(
    model: mujoco.MjModel, data: mujoco.MjData, poses: Mapping[str, npt.ArrayLike]
) -> None:
    """Set the free joints of the named instruments to their poses X_WI (4, 4) [m] (no physics).

    Runs ``mj_forward`` afterwards, so bodies, sites and cameras are current.
    """
    for name, pose in poses.items():
        X = as_float_array(pose, "X_WI", trailing=(4, 4)).reshape(4, 4)
        a = _qpos_address(model, name)
        data.qpos[a : a + 3] = X[:3, 3]
        data.qpos[a + 3 : a + 7] = quaternion_from_matrix(X[:3, :3])
        data.qvel[model.jnt_dofadr[model.body(name).jntadr[0]] :][:6] = 0.0
    mujoco.mj_forward(model, data)


def place_instruments(world: World, poses: Mapping[str, npt.ArrayLike]) -> dict[str, FloatArray]:
    """Put instruments at poses X_WI (4, 4) [m] together and let them settle on the table.

    The settled state becomes the world's rest state (every later ``reset`` starts there); the
    world is then reset with the arm where it was. Instruments not named stay where they rest.

    Args:
        world: The world.
        poses: Pose of each instrument to move, by name; each should clear the others and the
            table (they fall and settle for :data:`~trocar.sim.world.SETTLE_TIME`).

    Returns:
        The settled pose (4, 4) [m] of every instrument of the scene, by name.

    Raises:
        UnknownNameError: a name that is not an instrument of the scene.
    """
    for name in poses:
        _qpos_address(world.model, name)
    items = list(poses.items())
    if not items:
        return {name: world.body_pose(name) for name in scene.INSTRUMENT_NAMES}
    model, data = world.model, world.data
    if data is None:
        raise TrocarError("the world is closed")
    arm = np.array(world.q)
    rest = world._rest_qpos
    for name, pose in items:
        X = as_float_array(pose, "X_WI", trailing=(4, 4)).reshape(4, 4)
        a = _qpos_address(model, name)
        rest[a : a + 3] = X[:3, 3]
        rest[a + 3 : a + 7] = quaternion_from_matrix(X[:3, :3])
    mujoco.mj_resetData(model, data)
    data.qpos[:] = rest
    data.qpos[world.scene.arm_qpos] = arm
    world._settle_with_arm_pinned(SETTLE_TIME)
    rest[:] = data.qpos
    world.reset(arm)
    return {name: world.body_pose(name) for name in scene.INSTRUMENT_NAMES}


def instrument_poses(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, FloatArray]:
    """The simulator's pose X_WI (4, 4) [m] of every instrument body (ground truth)."""
    mujoco.mj_kinematics(model, data)
    out = {}
    for name in scene.INSTRUMENT_NAMES:
        b = data.body(name)
        X = np.eye(4)
        X[:3, :3] = np.asarray(b.xmat).reshape(3, 3)
        X[:3, 3] = b.xpos
        out[name] = X
    return out


__all__ = ["instrument_poses", "place_in_data", "place_instruments"]
