"""Controllers as pure functions and small objects (no engine handles, no mujoco import).

- :mod:`trocar.control.computed_torque`: the arm's computed-torque law. Controllers consume a
  model of the robot's dynamics through the :class:`~trocar.control.computed_torque.ArmDynamics`
  protocol, which :mod:`trocar.sim.dynamics_model` implements with the controller's own MuJoCo
  model (never the simulated world's data).
- :mod:`trocar.control.fingers`: per-finger tactile force control (paper Fig. 2).
- :mod:`trocar.control.grasp_quality`: force closure and the Ferrari-Canny epsilon.
- :mod:`trocar.control.rcm_loop`: the adaptive RCM loop (paper Fig. 9) on the measured shaft.
"""

from trocar.control.computed_torque import (
    ArmDynamics,
    ComputedTorqueController,
    ControlOutput,
    Gains,
    computed_torque,
)

__all__ = ["ArmDynamics", "ComputedTorqueController", "ControlOutput", "Gains", "computed_torque"]
