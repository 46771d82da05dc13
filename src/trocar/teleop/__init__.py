"""Teleoperation of the instrument tip under the RCM, in physics (``trocar teleop``).

- :class:`TeleopSession`: the automatic pick and insertion, then the tip driven from code or from
  the browser (:meth:`~TeleopSession.move_master`, :meth:`~TeleopSession.command_tip`, the
  clutch), and a run directory of the session.
- :class:`TeleopOptions`: motion scaling (1:3), tremor filter, speed and body limits.
- :class:`TipCommander`: the master-to-tip mapping alone; :func:`pivot_ik`: the exact pivot IK.
"""

from trocar.teleop.commander import TeleopOptions, TipCommander
from trocar.teleop.controller import TeleopController, pivot_ik
from trocar.teleop.session import TeleopError, TeleopSession

__all__ = [
    "TeleopController",
    "TeleopError",
    "TeleopOptions",
    "TeleopSession",
    "TipCommander",
    "pivot_ik",
]
