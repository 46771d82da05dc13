"""Free-space motion planning in the iiwa's 7-D joint space (OMPL 2, TOPP-RA).

- :func:`plan_free` (:mod:`~trocar.planning.freespace.planner`): validity of the ends, OMPL
  search (RRTConnect by default, RRT* for comparison), shortcutting, time parameterisation and
  the dense re-check; returns a :class:`FreeSpacePlan`.
- :class:`FreeSpaceOptions` (:mod:`~trocar.planning.freespace.options`): the settings and why
  their defaults are what they are.
- :class:`ClearanceChecker` and :class:`StateValidity`
  (:mod:`~trocar.planning.freespace.validity`): what a collision checker must offer (the MuJoCo
  checker of ``trocar.sim`` implements it) and the validity of one configuration.
- :class:`TimedPath`, :func:`time_parameterise` (:mod:`~trocar.planning.freespace.timed`):
  the trajectory, ``sample(t) -> (q, qd, qdd)``.
- :func:`displacement_radii`, :func:`displacement_bound`, :func:`recheck`
  (:mod:`~trocar.planning.freespace.recheck`): the bound on Cartesian motion per joint step and
  the re-check built on it.
"""

from trocar.planning.freespace.options import (
    DEFAULT_JOINT_ACCELERATION,
    DEFAULT_JOINT_SPEED,
    PLANNERS,
    FreeSpaceError,
    FreeSpaceOptions,
    PlannerName,
)
from trocar.planning.freespace.planner import FreeSpacePlan, plan_free
from trocar.planning.freespace.recheck import (
    RecheckResult,
    displacement_bound,
    displacement_radii,
    recheck,
)
from trocar.planning.freespace.timed import TimedPath, time_parameterise
from trocar.planning.freespace.validity import (
    ClearanceChecker,
    ProximityReporter,
    StateValidity,
    elbow_sides_differ,
)

__all__ = [
    "DEFAULT_JOINT_ACCELERATION",
    "DEFAULT_JOINT_SPEED",
    "PLANNERS",
    "ClearanceChecker",
    "FreeSpaceError",
    "FreeSpaceOptions",
    "FreeSpacePlan",
    "PlannerName",
    "ProximityReporter",
    "RecheckResult",
    "StateValidity",
    "TimedPath",
    "displacement_bound",
    "displacement_radii",
    "elbow_sides_differ",
    "plan_free",
    "recheck",
    "time_parameterise",
]
