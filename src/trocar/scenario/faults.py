"""The ``[faults.*]`` tables of a scenario: seeded fault injection, all off by default.

Each table switches one fault on (:class:`FaultsSpec`; the injector is
:class:`trocar.sim.faults.FaultInjector`). A fault with a ``time_s`` starts ``time_s`` after the
first tick of the phase named by its ``phase`` (default ``"pivot"``; a phase of the physics task,
e.g. ``insertion``, ``still``, ``transport``); the tracker, breathing and torque noise act for the
whole run. Vectors are in the world frame. Random draws come from the scenario's seed.

- ``[faults.tracker]`` ``position_std_m``, ``rotation_std_rad``, ``rate_hz``, ``latency_s``: the
  optical tracker's noise, update rate and delay.
- ``[faults.tracker_dropout]`` ``time_s``, ``duration_s``: the tracker sees nothing.
- ``[faults.fulcrum_shift]`` ``time_s``, ``offset_m``, ``ramp_s`` (default 0.2 s): the patient
  moves; the trocar point, the wall and the phantom move by ``offset_m`` over ``ramp_s``.
- ``[faults.breathing]`` ``amplitude_m``, ``frequency_hz``, ``direction``: the trocar point, the
  wall and the phantom move by ``amplitude_m sin(2 pi f t)`` along ``direction``.
- ``[faults.impulse]`` ``time_s``, ``force_n``, ``duration_s`` (default 0.05 s): a push on the
  instrument at its centre of mass.
- ``[faults.torque_noise]`` ``std_nm``: Gaussian noise on every joint torque, every tick.
- ``[faults.camera_dropout]`` ``time_s``, ``duration_s``: the cameras see nothing (for the vision
  pick; the physics task without perception accepts and ignores it). Its ``phase`` defaults to
  ``"pick"``, the phase that uses the cameras.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.planning.pivot_task import TASK_PHASES
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError

#: Phases a fault's ``phase`` may name: every phase of the task, once.
FAULT_PHASES = tuple(dict.fromkeys(TASK_PHASES))
#: Longest fault time or duration [s].
MAX_TIME_S = 3600.0


def _time(value: object, key: str, *, positive: bool = False) -> float:
    return f.real(value, key, unit="s", low=0.0, high=MAX_TIME_S, low_open=positive)


def _phase(value: object, key: str) -> str:
    return f.choice(value, key, FAULT_PHASES)


def _xyz(value: object, key: str, unit: str) -> FloatArray:
    return f.vector(value, key, length=3, unit=unit)


@dataclass(frozen=True, eq=False)
class TrackerFault(f.ArrayEquality):
    """``[faults.tracker]``: noise (std per component), rate [Hz] and latency [s]."""

    position_std_m: float = 0.0
    rotation_std_rad: float = 0.0
    rate_hz: float = 1000.0
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        k = "faults.tracker."
        std = f.real(self.position_std_m, k + "position_std_m", unit="m", low=0.0, high=0.1)
        f.assign(self, "position_std_m", std)
        rot = f.real(self.rotation_std_rad, k + "rotation_std_rad", unit="rad", low=0.0, high=1.0)
        f.assign(self, "rotation_std_rad", rot)
        rate = f.real(self.rate_hz, k + "rate_hz", unit="Hz", low=1.0, high=1000.0)
        f.assign(self, "rate_hz", rate)
        latency = f.real(self.latency_s, k + "latency_s", unit="s", low=0.0, high=1.0)
        f.assign(self, "latency_s", latency)


@dataclass(frozen=True, eq=False)
class WindowFault(f.ArrayEquality):
    """``[faults.tracker_dropout]`` / ``[faults.camera_dropout]``: an outage of ``duration_s``."""

    time_s: float = 0.0
    duration_s: float = 0.1
    phase: str = "pivot"
    key: str = field(default="faults.tracker_dropout", repr=False, compare=False)

    def __post_init__(self) -> None:
        """Validate."""
        f.assign(self, "time_s", _time(self.time_s, f"{self.key}.time_s"))
        duration = _time(self.duration_s, f"{self.key}.duration_s", positive=True)
        f.assign(self, "duration_s", duration)
        f.assign(self, "phase", _phase(self.phase, f"{self.key}.phase"))


@dataclass(frozen=True, eq=False)
class FulcrumShift(f.ArrayEquality):
    """``[faults.fulcrum_shift]``: the patient moves by ``offset_m`` [m] over ``ramp_s``."""

    offset_m: FloatArray = field(default_factory=lambda: frozen([0.0, 0.0, 0.0]))
    time_s: float = 0.0
    ramp_s: float = 0.2
    phase: str = "pivot"

    def __post_init__(self) -> None:
        """Validate."""
        k = "faults.fulcrum_shift."
        offset = _xyz(self.offset_m, k + "offset_m", "m")
        if np.linalg.norm(offset) > 0.03:
            raise ScenarioError(
                f"{k}offset_m must be at most 0.03 m long (the port's capture radius), got "
                f"{offset.tolist()}",
                key=k + "offset_m",
            )
        f.assign(self, "offset_m", offset)
        f.assign(self, "time_s", _time(self.time_s, k + "time_s"))
        f.assign(self, "ramp_s", _time(self.ramp_s, k + "ramp_s", positive=True))
        f.assign(self, "phase", _phase(self.phase, k + "phase"))


@dataclass(frozen=True, eq=False)
class Breathing(f.ArrayEquality):
    """``[faults.breathing]``: ``amplitude_m sin(2 pi frequency_hz t)`` along ``direction``."""

    amplitude_m: float = 0.005
    frequency_hz: float = 0.25
    direction: FloatArray = field(default_factory=lambda: frozen([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        """Validate."""
        k = "faults.breathing."
        amp = f.real(self.amplitude_m, k + "amplitude_m", unit="m", low=0.0, high=0.03)
        f.assign(self, "amplitude_m", amp)
        freq = f.real(self.frequency_hz, k + "frequency_hz", unit="Hz", low=0.0, high=5.0)
        f.assign(self, "frequency_hz", freq)
        direction = _xyz(self.direction, k + "direction", "")
        if not np.any(direction):
            raise ScenarioError(f"{k}direction must be nonzero", key=k + "direction")
        f.assign(self, "direction", frozen(direction / np.linalg.norm(direction)))


@dataclass(frozen=True, eq=False)
class Impulse(f.ArrayEquality):
    """``[faults.impulse]``: ``force_n`` [N] on the instrument for ``duration_s``."""

    force_n: FloatArray = field(default_factory=lambda: frozen([0.0, 0.0, 0.0]))
    time_s: float = 0.0
    duration_s: float = 0.05
    phase: str = "pivot"

    def __post_init__(self) -> None:
        """Validate."""
        k = "faults.impulse."
        force = _xyz(self.force_n, k + "force_n", "N")
        if np.linalg.norm(force) > 1000.0:
            raise ScenarioError(f"{k}force_n must be at most 1000 N long", key=k + "force_n")
        f.assign(self, "force_n", force)
        f.assign(self, "time_s", _time(self.time_s, k + "time_s"))
        f.assign(self, "duration_s", _time(self.duration_s, k + "duration_s", positive=True))
        f.assign(self, "phase", _phase(self.phase, k + "phase"))


@dataclass(frozen=True, eq=False)
class TorqueNoise(f.ArrayEquality):
    """``[faults.torque_noise]``: Gaussian noise of ``std_nm`` [N m] on every joint torque."""

    std_nm: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        std = f.real(self.std_nm, "faults.torque_noise.std_nm", unit="N m", low=0.0, high=100.0)
        f.assign(self, "std_nm", std)


#: The fault tables, by name, and their classes.
FAULT_TYPES: dict[str, type[Any]] = {
    "tracker": TrackerFault,
    "tracker_dropout": WindowFault,
    "fulcrum_shift": FulcrumShift,
    "breathing": Breathing,
    "impulse": Impulse,
    "torque_noise": TorqueNoise,
    "camera_dropout": WindowFault,
}


@dataclass(frozen=True, eq=False)
class FaultsSpec(f.ArrayEquality):
    """The faults switched on (None: off)."""

    tracker: TrackerFault | None = None
    tracker_dropout: WindowFault | None = None
    fulcrum_shift: FulcrumShift | None = None
    breathing: Breathing | None = None
    impulse: Impulse | None = None
    torque_noise: TorqueNoise | None = None
    camera_dropout: WindowFault | None = None

    @property
    def active(self) -> tuple[str, ...]:
        """The names of the faults switched on."""
        return tuple(a.name for a in fields(self) if getattr(self, a.name) is not None)

    def to_dict(self) -> dict[str, Any]:
        """The ``[faults.*]`` tables of the faults switched on."""
        out: dict[str, Any] = {}
        for name in self.active:
            spec = getattr(self, name)
            out[name] = {
                a.name: _plain(getattr(spec, a.name)) for a in fields(spec) if a.name != "key"
            }
        return out


def _plain(value: object) -> object:
    return value.tolist() if isinstance(value, np.ndarray) else value


def parse_faults(value: object) -> FaultsSpec:
    """``[faults]`` with its sub-tables into a :class:`FaultsSpec` (unknown names refused)."""
    table = f.table(value, "faults")
    f.check_keys(table, list(FAULT_TYPES), "faults")
    specs: dict[str, Any] = {}
    for name, cls in FAULT_TYPES.items():
        if name not in table:
            continue
        key = f"faults.{name}"
        sub = dict(f.table(table[name], key))
        names = [a.name for a in fields(cls) if a.name != "key"]
        f.check_keys(sub, names, key)
        if cls is WindowFault:
            sub["key"] = key
        if name == "camera_dropout":  # the cameras serve the pick: its window counts from it
            sub.setdefault("phase", "pick")
        specs[name] = cls(**sub)
    return FaultsSpec(**specs)


__all__ = [
    "FAULT_PHASES",
    "FAULT_TYPES",
    "Breathing",
    "FaultsSpec",
    "FulcrumShift",
    "Impulse",
    "TorqueNoise",
    "TrackerFault",
    "WindowFault",
    "parse_faults",
]
