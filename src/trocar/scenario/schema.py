"""The scenario: frozen dataclasses validated at construction, with their resolved TOML form.

A :class:`Scenario` holds every setting of one surgical task in SI units: the port
(:class:`PortSpec`, :mod:`~trocar.scenario.port`), the instrument in the hand, the motion limits,
the abdominal wall and the pivot planner (:class:`InstrumentSpec`, :class:`MotionSpec`,
:class:`WallSpec`, :class:`PlannerSpec`, :mod:`~trocar.scenario.parts`), and the tip path in the
fulcrum frame {F} with the tool roll along it. Every field has a default (the paper's RP3b task
on port F2), every value is checked when a dataclass is built, and a bad value raises a
:class:`~trocar.scenario.errors.ScenarioError` naming its dotted key (``motion.tip_speed``),
what was given and what is allowed. :meth:`Scenario.to_toml` writes the resolved scenario, which
:func:`trocar.scenario.load_scenario` reads back to an equal one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from trocar.rcm.paths import RollProfile, TipPath, check_path, rp3b_line
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError
from trocar.scenario.faults import FaultsSpec
from trocar.scenario.parts import (
    DEFAULT_SHAFT_IN_FLANGE,
    DEFAULT_START_Q,
    DEFAULT_TIP_IN_FLANGE,
    InstrumentSpec,
    MotionSpec,
    PlannerSpec,
    WallSpec,
)
from trocar.scenario.port import PORT_CHOICES, PortSpec
from trocar.scenario.safety import RcmLoopSpec, SafetySpec
from trocar.scenario.table import CameraSpec, PickSpec, TableSpec
from trocar.scenario.toml_writer import dumps

__all__ = [
    "DEFAULT_SHAFT_IN_FLANGE",
    "DEFAULT_START_Q",
    "DEFAULT_TIP_IN_FLANGE",
    "PORT_CHOICES",
    "CameraSpec",
    "InstrumentSpec",
    "MotionSpec",
    "PickSpec",
    "PlannerSpec",
    "PortSpec",
    "RcmLoopSpec",
    "SafetySpec",
    "Scenario",
    "TableSpec",
    "WallSpec",
    "roll_to_dict",
]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_SEED_MAX = 2**63 - 1
#: Longest tip path accepted [m]: far beyond any path inside a body, short enough for
#: :func:`~trocar.rcm.paths.check_path` to sample it every 0.5 mm.
MAX_PATH_LENGTH = 100.0
#: Shortest tip path accepted [m]: a shorter one is no motion, and the pivot planner cannot time
#: paths of 1e-300 m (their derivatives are not finite).
MIN_PATH_LENGTH = 1e-4
#: Longest pivot accepted [s] (path length over ``motion.tip_speed``): an hour of simulated time
#: is 3.6e6 control ticks of the physics run.
MAX_PIVOT_S = 3600.0


def roll_to_dict(roll: RollProfile) -> dict[str, Any]:
    """The ``[path.roll]`` table of a roll profile (the inverse of the loader's reading).

    Two equal knots give ``kind = "constant"``, two others ``"linear"``, more ``"piecewise"``.
    """
    if len(roll.s_knots) == 2:
        if roll.rolls[0] == roll.rolls[1]:
            return {"kind": "constant", "roll": roll.rolls[0]}
        return {"kind": "linear", "roll0": roll.rolls[0], "roll1": roll.rolls[1]}
    return {"kind": "piecewise", "s_knots": list(roll.s_knots), "rolls": list(roll.rolls)}


@dataclass(frozen=True, eq=False)
class Scenario:
    """One surgical task, resolved: every default filled in, every value validated.

    Attributes:
        name: Short name, letters, digits, ``_ . -`` (at most 64, starting with a letter or
            digit): it names the run directory.
        description: Free text.
        seed: Seed of every random choice of the run, int in [0, 2^63 - 1].
        port: The trocar port.
        instrument: The instrument in the hand.
        path: Tip path in {F} [m], :data:`MIN_PATH_LENGTH` to :data:`MAX_PATH_LENGTH` long
            and pivoted in at most :data:`MAX_PIVOT_S` at ``motion.tip_speed``; checked by
            :func:`trocar.rcm.paths.check_path` against ``instrument.max_insertion`` (inside
            the body, within the insertion).
        roll: Tool roll about the shaft along the path [rad].
        motion: Speed limits, approach and dwell.
        wall: Abdominal wall model.
        planner: Pivot planner settings.
        pick: The instrument the task picks.
        table: Where the instruments lie on the tool table (:mod:`trocar.scenario.table`).
        camera: The stereo images' size and the scene's light scale.
        rcm_loop: The RCM loop's trocar point (registered or tracked).
        safety: Limits of the safety monitor.
        faults: The faults injected (all off by default).

    Two scenarios are equal when their :meth:`to_dict` are.
    """

    name: str
    description: str = ""
    seed: int = 0
    port: PortSpec = field(default_factory=lambda: PortSpec.named("F2"))
    instrument: InstrumentSpec = field(default_factory=InstrumentSpec)
    path: TipPath = field(default_factory=rp3b_line)
    roll: RollProfile = field(default_factory=RollProfile.constant)
    motion: MotionSpec = field(default_factory=MotionSpec)
    wall: WallSpec = field(default_factory=WallSpec)
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    pick: PickSpec = field(default_factory=PickSpec)
    table: TableSpec = field(default_factory=TableSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    rcm_loop: RcmLoopSpec = field(default_factory=RcmLoopSpec)
    safety: SafetySpec = field(default_factory=SafetySpec)
    faults: FaultsSpec = field(default_factory=FaultsSpec)

    def __post_init__(self) -> None:
        """Validate the scalars, the parts' types and the path against the instrument.

        Raises:
            ScenarioError: a bad name, description or seed; a part of the wrong type; or a path
                that leaves the body or needs more insertion (with check_path's message, which
                names the first offending s and point), one longer than
                :data:`MAX_PATH_LENGTH` or shorter than :data:`MIN_PATH_LENGTH`, or a pivot at
                ``motion.tip_speed`` longer than :data:`MAX_PIVOT_S` (key ``motion.tip_speed``).
        """
        name = f.string(self.name, "name")
        if not _NAME.fullmatch(name):
            raise ScenarioError(
                "name must be 1 to 64 letters, digits, '_', '.' or '-' starting with a letter "
                f"or digit, got {name!r}",
                key="name",
            )
        f.string(self.description, "description")
        f.assign(self, "seed", f.integer(self.seed, "seed", low=0, high=_SEED_MAX))
        parts = {
            "port": PortSpec,
            "instrument": InstrumentSpec,
            "path": TipPath,
            "roll": RollProfile,
            "motion": MotionSpec,
            "wall": WallSpec,
            "planner": PlannerSpec,
            "pick": PickSpec,
            "table": TableSpec,
            "camera": CameraSpec,
            "rcm_loop": RcmLoopSpec,
            "safety": SafetySpec,
            "faults": FaultsSpec,
        }
        for key, cls in parts.items():
            if not isinstance(getattr(self, key), cls):
                raise ScenarioError(
                    f"{key} must be a {cls.__name__}, got {type(getattr(self, key)).__name__}",
                    key=key,
                )
        if not self.path.length <= MAX_PATH_LENGTH:
            raise ScenarioError(
                f"path: the {self.path.kind} path is {self.path.length:g} m long; allowed are "
                f"tip paths up to {MAX_PATH_LENGTH:g} m inside the body",
                key="path",
            )
        if not self.path.length >= MIN_PATH_LENGTH:
            raise ScenarioError(
                f"path: the {self.path.kind} path is {self.path.length:g} m long; allowed are "
                f"tip paths of at least {MIN_PATH_LENGTH:g} m",
                key="path",
            )
        pivot_s = self.path.length / self.motion.tip_speed
        if pivot_s > MAX_PIVOT_S:
            raise ScenarioError(
                f"motion.tip_speed: the {self.path.length:g} m {self.path.kind} path at "
                f"{self.motion.tip_speed:g} m/s takes {pivot_s:g} s; allowed are pivots of at "
                f"most {MAX_PIVOT_S:g} s (raise motion.tip_speed or shorten the path)",
                key="motion.tip_speed",
            )
        check = check_path(self.path, max_insertion=self.instrument.max_insertion)
        if not check.success:
            raise ScenarioError(f"path: {check.reason}", key="path")

    def __eq__(self, other: object) -> bool:
        """Equal when the resolved tables (:meth:`to_dict`) are equal."""
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as nested plain Python values (the tables of the TOML file)."""

        def plain(spec: object) -> dict[str, Any]:
            out = {}
            for a in fields(spec):  # type: ignore[arg-type]
                value = getattr(spec, a.name)
                out[a.name] = value.tolist() if isinstance(value, np.ndarray) else value
            return out

        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "port": self.port.to_dict(),
            "instrument": plain(self.instrument),
            "path": {**self.path.describe(), "roll": roll_to_dict(self.roll)},
            "motion": plain(self.motion),
            "wall": plain(self.wall),
            "planner": plain(self.planner),
            "pick": plain(self.pick),
            "table": self.table.to_dict(),
            "camera": plain(self.camera),
            "rcm_loop": self.rcm_loop.to_dict(),
            "safety": self.safety.to_dict(),
            "faults": self.faults.to_dict(),
        }

    def to_toml(self) -> str:
        """The resolved scenario as TOML text that loads back to an equal scenario."""
        header = (
            f"# trocar scenario {self.name!r}, resolved: every default filled in.\n"
            "# SI units (m, rad, s, N); the tip path is in the fulcrum frame {F}.\n\n"
        )
        return header + dumps(self.to_dict())
