"""The phases of the physics task, one file each, in the order they run.

- :class:`~trocar.task.phases.home.StartAtHome`: the arm at the scenario's start pose.
- :class:`~trocar.task.phases.register_port.RegisterPort`: with ``[port] source = "vision"``, the
  port registered by stereo from the phantom scan pose (the task is planned with the estimate).
- :class:`~trocar.task.phases.pick.Pick`: to the pregrasp, descend, close under force control,
  lift (from the ground-truth pose; ``--perception ground-truth``).
- :class:`~trocar.task.phases.vision_pick.VisionPick`: the pick on vision (the default): scan,
  detect, IBVS to the pre-grasp view, stereo pose, then the same grasp.
- :class:`~trocar.task.phases.transport.Transport`: the task planned with the measured grasp; the
  instrument carried to above the port.
- :class:`~trocar.task.phases.rcm_task.RcmTask`: measured again, re-planned, then approach,
  insertion, pivot, still, pivot_reverse, still and retraction under the adaptive RCM loop.
- :class:`~trocar.task.phases.place.Place`: the instrument put back where it was picked.
- :class:`~trocar.task.phases.home.ReturnHome`: back to the start pose.
"""

from trocar.task.phases.home import ReturnHome, StartAtHome
from trocar.task.phases.pick import Pick
from trocar.task.phases.place import Place
from trocar.task.phases.rcm_task import RcmTask
from trocar.task.phases.register_port import RegisterPort
from trocar.task.phases.transport import Transport
from trocar.task.phases.vision_pick import VisionPick

__all__ = [
    "Pick",
    "Place",
    "RcmTask",
    "RegisterPort",
    "ReturnHome",
    "StartAtHome",
    "Transport",
    "VisionPick",
]
