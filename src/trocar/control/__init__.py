"""Controllers as pure functions and small objects (no engine handles, no mujoco import).

:mod:`trocar.control.computed_torque` holds the arm's computed-torque law. Controllers consume a
model of the robot's dynamics through the :class:`~trocar.control.computed_torque.ArmDynamics`
protocol, which :mod:`trocar.sim.dynamics_model` implements with the controller's own MuJoCo
model (never the simulated world's data).
"""

from trocar.control.computed_torque import (
    ArmDynamics,
    ComputedTorqueController,
    ControlOutput,
    Gains,
    computed_torque,
)

__all__ = ["ArmDynamics", "ComputedTorqueController", "ControlOutput", "Gains", "computed_torque"]
