"""Options of the free-space planner, validated at construction.

Defaults and why:

- ``manipulability_floor`` 5e-3: Yoshikawa's ``M = sqrt(det(J J^T))`` of the flange Jacobian
  grows about linearly with the elbow angle near the stretched arm, ``M ~ 0.1 |q4|`` (median
  over random configurations; ``q4 = 0`` is singular for every other joint value, while
  ``q2 = 0`` or ``q6 = 0`` alone are not). 5e-3 therefore keeps ``|q4|`` above about 0.05 rad
  (3 deg); it excludes 5.5 % of uniformly random configurations (72 % of those within 0.2 rad of
  ``q4 = 0``). The task's configurations sit well above it: the scenario start 0.096, the
  top-down pregrasp/grasp/lift poses of the four instruments 0.088-0.14, the rp3b approach end
  0.043 (physics grasp, roll 0) and 0.081 (scenario grasp), the lowest point of the physics
  approach move 0.012, the rp3b pivot >= 0.073. A start pose on the other side of ``q4 = 0``
  (the scenarios' old one) gave an approach down to 2.7e-4, which the floor forbids.
- ``range`` 1.0 rad: the longest tree extension (OMPL's default is 20 % of the 14 rad extent of
  the joint box, 2.8 rad, which wastes motion checks on long edges in the cluttered table area).
- ``resolution`` 0.01 rad: joint-space distance between the states OMPL checks on an edge. A
  0.01 rad step moves the arm's points by up to ``sum_j |dq_j| r_j`` (typically a few mm, at
  worst 36 mm when all joints move together with a 0.6 m lever); the 10 mm clearance absorbs the
  typical case and the dense re-check of the timed path (``recheck_step_m``) makes the guarantee.
- ``retries`` 3: a fresh seed per try; a try fails when the search exhausts ``budget_s`` or its
  timed path fails the re-check twice (the second time with a path that follows the waypoints
  more closely).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array, frozen
from trocar.robots import iiwa14

PlannerName = Literal["rrtconnect", "rrtstar"]
PLANNERS: tuple[PlannerName, ...] = ("rrtconnect", "rrtstar")

#: Default joint speed limits: half the data sheet's, as the scenarios' default [rad/s].
DEFAULT_JOINT_SPEED = frozen(0.5 * np.asarray(iiwa14.QD_MAX))
#: Default joint acceleration limits: the scenarios' default 1 rad/s^2 [rad/s^2].
DEFAULT_JOINT_ACCELERATION = frozen(np.full(iiwa14.N_JOINTS, 1.0))


class FreeSpaceError(TrocarError, ValueError):
    """An option or an argument of the free-space planner is not allowed."""


def _positive(name: str, value: float, *, unit: str, allow_zero: bool = False) -> float:
    number = float(value)
    ok = math.isfinite(number) and (number >= 0.0 if allow_zero else number > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise FreeSpaceError(f"{name} must be a finite number {bound} [{unit}], got {value!r}")
    return number


def _limits(name: str, value: npt.ArrayLike, unit: str) -> FloatArray:
    array = as_float_array(value, name, trailing=(iiwa14.N_JOINTS,)).reshape(iiwa14.N_JOINTS)
    if array.ndim != 1 or not (array > 0.0).all():
        raise FreeSpaceError(f"{name} must be 7 positive values [{unit}], got {array.tolist()}")
    return frozen(array)


@dataclass(frozen=True, kw_only=True)
class FreeSpaceOptions:
    """Settings of :func:`~trocar.planning.freespace.plan_free` (SI units; see the module).

    Attributes:
        planner: ``"rrtconnect"`` (bidirectional RRT, stops at the first path) or ``"rrtstar"``
            (asymptotically optimal, searches the whole budget and keeps the shortest path).
        budget_s: Time limit of the search of one try [s] (> 0).
        seed: Seed of the try 0; try k uses ``seed + k`` (OMPL's sampler and the simplifier).
        clearance: Smallest distance to the scene (and the arm to itself) of a valid state [m].
        manipulability_floor: Smallest manipulability of a valid state (>= 0).
        range: Longest tree extension of the search [rad] (joint-space L2).
        resolution: Joint-space distance between checked states along an edge [rad].
        retries: Extra tries with the next seeds before the plan fails with ``no_path``.
        max_checks: Most state validity checks of one try's search (None: the time budget
            only). A search that ends on its check count does not depend on the machine's
            speed, so RRT*, which always searches to the end, becomes reproducible too.
        joint_speed: Joint speed limits of the time parameterisation [rad/s] (7,).
        joint_acceleration: Joint acceleration limits [rad/s^2] (7,).
        lever_m: Distance from the flange of the farthest point the arm carries (hand, held
            instrument) [m]; enters the displacement bound of the re-check.
        recheck_step_m: Largest displacement of any arm point between two re-check states [m].
        recheck_clearance: Smallest clearance accepted by the re-check at its states [m]
            (default half of ``clearance``): with ``recheck_step_m`` between the states, the
            clearance along the whole timed path is at least this less ``recheck_step_m``.
        max_gap: Longest joint-space distance between the knots of the timed path's spline
            [rad]: every simplified edge is split so, which keeps the spline close to the
            checked edges (the repair halves it twice).
    """

    planner: PlannerName = "rrtconnect"
    budget_s: float = 1.0
    seed: int = 0
    clearance: float = 0.010
    manipulability_floor: float = 5e-3
    range: float = 1.0
    resolution: float = 0.01
    retries: int = 3
    max_checks: int | None = None
    joint_speed: FloatArray = field(default_factory=lambda: DEFAULT_JOINT_SPEED)
    joint_acceleration: FloatArray = field(default_factory=lambda: DEFAULT_JOINT_ACCELERATION)
    lever_m: float = 0.6
    recheck_step_m: float = 0.001
    recheck_clearance: float | None = None
    max_gap: float = 0.1

    def __post_init__(self) -> None:
        """Validate every option.

        Raises:
            FreeSpaceError: an unknown planner, a non-positive budget, step or limit, a negative
                clearance, floor or retry count, or a seed that is not an integer.
        """
        if self.planner not in PLANNERS:
            raise FreeSpaceError(
                f"planner must be one of {', '.join(PLANNERS)}, got {self.planner!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise FreeSpaceError(f"seed must be an integer, got {self.seed!r}")
        if isinstance(self.retries, bool) or not isinstance(self.retries, int) or self.retries < 0:
            raise FreeSpaceError(f"retries must be an integer >= 0, got {self.retries!r}")
        if self.max_checks is not None and (
            isinstance(self.max_checks, bool)
            or not isinstance(self.max_checks, int)
            or self.max_checks < 1
        ):
            raise FreeSpaceError(
                f"max_checks must be None or an integer >= 1, got {self.max_checks!r}"
            )
        put = object.__setattr__
        put(self, "seed", int(self.seed))
        put(self, "budget_s", _positive("budget_s", self.budget_s, unit="s"))
        put(self, "clearance", _positive("clearance", self.clearance, unit="m", allow_zero=True))
        floor = self.manipulability_floor
        put(
            self,
            "manipulability_floor",
            _positive("manipulability_floor", floor, unit="-", allow_zero=True),
        )
        put(self, "range", _positive("range", self.range, unit="rad"))
        put(self, "resolution", _positive("resolution", self.resolution, unit="rad"))
        put(self, "lever_m", _positive("lever_m", self.lever_m, unit="m", allow_zero=True))
        put(self, "recheck_step_m", _positive("recheck_step_m", self.recheck_step_m, unit="m"))
        put(self, "max_gap", _positive("max_gap", self.max_gap, unit="rad"))
        if self.recheck_clearance is not None:
            value = self.recheck_clearance
            put(
                self,
                "recheck_clearance",
                _positive("recheck_clearance", value, unit="m", allow_zero=True),
            )
        put(self, "joint_speed", _limits("joint_speed", self.joint_speed, "rad/s"))
        put(
            self,
            "joint_acceleration",
            _limits("joint_acceleration", self.joint_acceleration, "rad/s^2"),
        )

    @property
    def recheck_floor(self) -> float:
        """The clearance the re-check demands at its states [m]."""
        return 0.5 * self.clearance if self.recheck_clearance is None else self.recheck_clearance
