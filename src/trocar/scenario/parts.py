"""The instrument, motion, wall and planner parts of a scenario (SI units, validated)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.rcm.frames import tool_in_flange
from trocar.rcm.pivot import PivotOptions
from trocar.robots import bh282, iiwa14, instrument
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError

#: Tip of the default grasp in the flange frame E [m]: the palm closes top-down on the handle
#: centre (adapter + palm face + half the handle's 0.05 m side below the flange), the shaft along
#: -x_E, so the tip lies a shaft length plus half the handle length away: (-0.49, 0, 0.095).
DEFAULT_TIP_IN_FLANGE = frozen(
    [
        -(instrument.SHAFT_LENGTH + float(instrument.HANDLE_SIZE[2]) / 2),
        0.0,
        bh282.ADAPTER_LENGTH + bh282.PALM_FACE_Z + float(instrument.HANDLE_SIZE[1]) / 2,
    ]
)
#: Default shaft direction toward the tip in E: -x_E.
DEFAULT_SHAFT_IN_FLANGE = frozen([-1.0, 0.0, 0.0])
#: Elbow-up start pose of the arm [rad], on the side of the elbow (q4 > 0) that the top-down
#: grasps and the pivots of the shipped scenarios plan on: a move between configurations on
#: opposite sides passes the stretched elbow q4 = 0, where the manipulability is 0.
DEFAULT_START_Q = frozen([0.0, -0.35, 0.0, 1.2, 0.0, -1.0, 0.0])


@dataclass(frozen=True, eq=False)
class InstrumentSpec(f.ArrayEquality):
    """How the instrument sits in the hand.

    Attributes:
        tip_in_flange: Tip point in the flange frame E [m], (3,), ``|p| <= 1``; default the
            top-down grasp of the handle centre, :data:`DEFAULT_TIP_IN_FLANGE`.
        shaft_in_flange: Shaft direction toward the tip in E, (3,), nonzero; kept as given,
            :attr:`X_ET` uses its direction (default ``-x_E``).
        max_insertion: Deepest tip distance from the fulcrum the shaft allows [m], in
            [:data:`MIN_INSERTION`, 0.415] (the shaft length).
    """

    tip_in_flange: FloatArray = field(default_factory=lambda: DEFAULT_TIP_IN_FLANGE)
    shaft_in_flange: FloatArray = field(default_factory=lambda: DEFAULT_SHAFT_IN_FLANGE)
    max_insertion: float = 0.30

    def __post_init__(self) -> None:
        """Validate the geometry.

        Raises:
            ScenarioError: a malformed vector, a zero shaft direction, a tip more than 1 m from
                the flange, or ``max_insertion`` out of range.
        """
        tip = f.vector(self.tip_in_flange, "instrument.tip_in_flange", length=3, unit="m")
        if np.any(np.abs(tip) > 1.0) or np.linalg.norm(tip) > 1.0:  # no overflow of the norm
            raise ScenarioError(
                f"instrument.tip_in_flange must lie within 1 m of the flange, got {tip.tolist()}",
                key="instrument.tip_in_flange",
            )
        shaft = f.vector(self.shaft_in_flange, "instrument.shaft_in_flange", length=3, unit="")
        if not np.any(shaft):
            raise ScenarioError(
                "instrument.shaft_in_flange must be a nonzero direction, got [0.0, 0.0, 0.0]",
                key="instrument.shaft_in_flange",
            )
        f.assign(self, "tip_in_flange", tip)
        f.assign(self, "shaft_in_flange", shaft)
        limit = instrument.SHAFT_LENGTH
        key = "instrument.max_insertion"
        depth = f.real(self.max_insertion, key, unit="m", low=0.0, high=limit, low_open=True)
        why = "the tip must reach 5 mm below the port plane and move there"
        f.assign(self, "max_insertion", f.within(depth, key, unit="m", low=MIN_INSERTION, why=why))

    @property
    def X_ET(self) -> FloatArray:
        """Tip frame in the flange frame (4, 4): :func:`trocar.rcm.frames.tool_in_flange`.

        The direction is scaled to a largest element of 1 first, so that no finite direction
        overflows or underflows when it is normalised.
        """
        shaft = self.shaft_in_flange / np.max(np.abs(self.shaft_in_flange))
        return tool_in_flange(self.tip_in_flange, shaft)


#: Smallest sensible motion limits and why: below them a phase lasts many minutes of simulated
#: time, which the physics run steps and samples at 1 kHz (a limit of 1e-300 plans 1e299 s).
SLOWEST: dict[str, tuple[float, str]] = {
    "tip_speed": (1e-3, "a slower tip takes over 100 s per 0.1 m of path"),
    "tip_acceleration": (1e-3, "slower, the tip takes over 20 s to reach 20 mm/s"),
    "insertion_speed": (1e-3, "slower, the deepest insertion takes over 700 s"),
    "joint_speed_factor": (0.01, "slower, a free-space move across a joint's range takes minutes"),
    "joint_acceleration": (0.01, "slower, a joint takes over 100 s to reach 1 rad/s"),
}
#: Stiffest sensible abdominal wall [N/m]: the wall force is held for the 1 ms control period on
#: the 0.2 kg instrument, an explicit spring that is stable only below ``4 m / dt^2`` = 8e5 N/m;
#: 1e5 keeps a factor 8 and is 200 times the paper's 500 N/m.
MAX_WALL_STIFFNESS = 1e5
#: Largest sensible pivot smoothness weight [1/rad]: at 1e3 one mrad of arm-angle travel already
#: outweighs the whole range [0, 1] of the mean dexterity; far larger weights overflow the search.
MAX_SMOOTHNESS = 1e3
#: Smallest sensible insertable length [m]: the tip must reach the tip paths' 5 mm margin below
#: the port plane (:func:`~trocar.rcm.paths.check_path`) and move there.
MIN_INSERTION = 0.01


@dataclass(frozen=True, eq=False)
class MotionSpec(f.ArrayEquality):
    """Speed limits, the approach and the still phases (SI units).

    Attributes:
        tip_speed: Tip speed limit along the path [m/s], in [0.001, 0.2] (:data:`SLOWEST`).
        tip_acceleration: Tip acceleration limit [m/s^2], in [0.001, 2].
        insertion_speed: Speed of the insertion and retraction along the port axis [m/s], in
            [0.001, 0.2].
        joint_speed_factor: Fraction of the iiwa data-sheet joint speeds, in [0.01, 1].
        joint_acceleration: Joint acceleration limit, the same for all joints [rad/s^2], in
            [0.01, 10].
        approach_height: Tip height above the port on its axis at the end of the approach [m],
            in (0, 0.3].
        dwell: Duration of each still phase [s], in [0, 60].
        start_q: Elbow-up start pose [rad], (7,), inside ``iiwa14.Q_MIN .. Q_MAX``.
    """

    tip_speed: float = 0.02
    tip_acceleration: float = 0.05
    insertion_speed: float = 0.02
    joint_speed_factor: float = 0.5
    joint_acceleration: float = 1.0
    approach_height: float = 0.05
    dwell: float = 1.0
    start_q: FloatArray = field(default_factory=lambda: DEFAULT_START_Q)

    def __post_init__(self) -> None:
        """Validate the ranges in the class docstring.

        A value <= 0 is refused with its type's range, a positive one below :data:`SLOWEST` with
        the reason.

        Raises:
            ScenarioError: a value out of range or of the wrong type.
        """
        bounds = {
            "tip_speed": (0.2, "m/s"),
            "tip_acceleration": (2.0, "m/s^2"),
            "insertion_speed": (0.2, "m/s"),
            "joint_speed_factor": (1.0, ""),
            "joint_acceleration": (10.0, "rad/s^2"),
            "approach_height": (0.3, "m"),
        }
        for name, (high, unit) in bounds.items():
            value = f.real(
                getattr(self, name), f"motion.{name}", unit=unit, low=0.0, high=high, low_open=True
            )
            if name in SLOWEST:
                low, why = SLOWEST[name]
                value = f.within(value, f"motion.{name}", unit=unit, low=low, why=why)
            f.assign(self, name, value)
        f.assign(self, "dwell", f.real(self.dwell, "motion.dwell", unit="s", low=0.0, high=60.0))
        q = f.vector(self.start_q, "motion.start_q", length=iiwa14.N_JOINTS, unit="rad")
        for i, (value, lo, hi) in enumerate(
            zip(q.tolist(), iiwa14.Q_MIN, iiwa14.Q_MAX, strict=True)
        ):
            if not lo <= value <= hi:
                raise ScenarioError(
                    f"motion.start_q[{i}] (joint {i + 1}) must lie inside the iiwa14 joint "
                    f"limits [{lo:.6f}, {hi:.6f}] rad (+-{np.rad2deg(hi):.0f} deg), got "
                    f"{value!r}",
                    key=f"motion.start_q[{i}]",
                )
        f.assign(self, "start_q", q)


@dataclass(frozen=True)
class WallSpec:
    """The abdominal wall model.

    Attributes:
        stiffness: Wall elasticity lambda [N/m], in [0, :data:`MAX_WALL_STIFFNESS`]: the wall
            force is ``lambda * e_s`` (the paper).
    """

    stiffness: float = 500.0

    def __post_init__(self) -> None:
        """Validate the stiffness.

        Raises:
            ScenarioError: negative, non-finite, not a number or stiffer than
                :data:`MAX_WALL_STIFFNESS`.
        """
        value = f.real(self.stiffness, "wall.stiffness", unit="N/m", low=0.0)
        why = "a stiffer wall makes the 1 ms step of the 0.2 kg instrument unstable"
        value = f.within(value, "wall.stiffness", unit="N/m", high=MAX_WALL_STIFFNESS, why=why)
        f.assign(self, "stiffness", value)


@dataclass(frozen=True)
class PlannerSpec:
    """Settings of the pivot planner (:class:`trocar.rcm.pivot.PivotOptions`).

    Attributes:
        psi_samples: Arm angles on the search grid, int in [12, 720].
        smoothness: Weight of the arm-angle travel against the mean dexterity [1/rad], in
            [0, :data:`MAX_SMOOTHNESS`].
        psi_mode: ``"optimal"`` (psi along the path maximises the objective) or ``"constant"``.
        tolerance: RCM tolerance of the interpolated trajectory [m], in [1e-12, 1e-6].
        limit_margin_deg: Margin kept from every joint limit [deg], in [0, 10].
        elbow_up: Require elbow-up configurations (``|q2| <= pi/2``).
    """

    psi_samples: int = 60
    smoothness: float = 0.001
    psi_mode: Literal["optimal", "constant"] = "optimal"
    tolerance: float = 1e-9
    limit_margin_deg: float = 1.0
    elbow_up: bool = True

    def __post_init__(self) -> None:
        """Validate the ranges in the class docstring.

        Raises:
            ScenarioError: a value out of range or of the wrong type.
        """
        f.assign(
            self,
            "psi_samples",
            f.integer(self.psi_samples, "planner.psi_samples", low=12, high=720),
        )
        smoothness = f.real(self.smoothness, "planner.smoothness", unit="1/rad", low=0.0)
        why = "a mrad of arm-angle travel then outweighs the whole dexterity range"
        smoothness = f.within(
            smoothness, "planner.smoothness", unit="1/rad", high=MAX_SMOOTHNESS, why=why
        )
        f.assign(self, "smoothness", smoothness)
        f.choice(self.psi_mode, "planner.psi_mode", ("optimal", "constant"))
        f.assign(
            self,
            "tolerance",
            f.real(self.tolerance, "planner.tolerance", unit="m", low=1e-12, high=1e-6),
        )
        f.assign(
            self,
            "limit_margin_deg",
            f.real(
                self.limit_margin_deg, "planner.limit_margin_deg", unit="deg", low=0.0, high=10.0
            ),
        )
        f.assign(self, "elbow_up", f.boolean(self.elbow_up, "planner.elbow_up"))

    def options(self) -> PivotOptions:
        """The pivot solver's options (the margin converted to [rad])."""
        return PivotOptions(
            psi_samples=self.psi_samples,
            smoothness=self.smoothness,
            psi_mode=self.psi_mode,
            tolerance_m=self.tolerance,
            limit_margin=float(np.deg2rad(self.limit_margin_deg)),
            elbow_up=self.elbow_up,
        )
