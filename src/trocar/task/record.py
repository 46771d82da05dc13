"""The typed results of a run: one :class:`PhaseOutcome` per phase, one :class:`RunRecord` per run.

Both are frozen. A phase returns its outcome; the runner (:mod:`trocar.task.phase`) collects them
and joins their tick logs; the mode (physics or kinematic) wraps them into a run record; the writer
(:mod:`trocar.task.writer`) turns the record into the run directory. Nothing is filled in later.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.scenario import Scenario
from trocar.sim.loop import TickLog, empty_log

#: How a phase ended: ``aborted`` is a stop by a monitor of the tick loop (a safety monitor);
#: ``interrupted`` (Ctrl-C) and ``error`` (an unexpected exception) end the run where they happen.
PhaseStatus = Literal["success", "failed", "aborted", "skipped", "interrupted", "error"]
#: How a run ended.
RunStatus = Literal["success", "failed", "aborted", "error", "interrupted"]


def _frozen(facts: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(facts or {}))


@dataclass(frozen=True)
class PhaseOutcome:
    """How one phase went.

    Attributes:
        name: The phase's name (a row of the summary's phase table).
        status: ``success``, ``failed`` (an expected failure: a plan or a grasp that fails),
            ``aborted`` (a monitor stopped the tick loop) or ``skipped`` (an earlier phase ended
            the run).
        reason: Why it did not succeed ("" on success).
        planning_time_s: Wall time spent planning it [s].
        start_s: Simulated time of its first tick [s] (None when it ran no tick).
        duration_s: Simulated time it ran [s].
        samples: Logged ticks.
        note: A short description for the reader of the summary ("" for none).
        facts: What it measured, for the summary (JSON-ready values and arrays), read-only.
        parts: The rows of its sub-phases, for a phase that runs several (the RCM task: approach,
            insertion, pivot, still, pivot_reverse, still, retraction); empty otherwise.
        log: Its ticks (an empty log for a phase that ran none).
    """

    name: str
    status: PhaseStatus
    reason: str = ""
    planning_time_s: float = 0.0
    start_s: float | None = None
    duration_s: float = 0.0
    samples: int = 0
    note: str = ""
    facts: Mapping[str, Any] = field(default_factory=dict)
    parts: tuple[PhaseOutcome, ...] = ()
    log: TickLog = field(default_factory=empty_log, repr=False)

    def __post_init__(self) -> None:
        """Freeze the facts."""
        object.__setattr__(self, "facts", _frozen(self.facts))

    @property
    def ok(self) -> bool:
        """Whether the phase succeeded."""
        return self.status == "success"

    def rows(self) -> list[dict[str, Any]]:
        """The summary rows of this phase: its parts', or its own."""
        if self.parts:
            return [row for part in self.parts for row in part.rows()]
        row: dict[str, Any] = {
            "name": self.name,
            "status": self.status,
            "planning_time_s": self.planning_time_s,
            "duration_s": self.duration_s,
            "start_s": self.start_s,
            "samples": self.samples,
        }
        if self.reason:
            row["reason"] = self.reason
        if self.note:
            row["note"] = self.note
        return [row]


@dataclass(frozen=True)
class Failure:
    """Where and why a run did not succeed."""

    phase: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        """``{"phase": ..., "reason": ...}``."""
        return {"phase": self.phase, "reason": self.reason}


@dataclass(frozen=True)
class RunRecord:
    """Everything a finished run produced, ready to be written.

    Attributes:
        scenario: The validated scenario it ran.
        mode: ``physics`` or ``kinematic``.
        status: ``success``, ``failed`` or ``aborted``.
        failure: The phase that ended it and why (None on success).
        phases: The outcome of every phase, in order (skipped ones included).
        log: All ticks, joined in phase order.
        fulcrum: The true trocar point (3,) [m] in W, as the simulation places it.
        wall_time_s: Wall time of the run [s].
        facts: Mode-level results for the summary (grasp, place, planner, timing, ...).
        images: Images (H, W, 3) uint8 the report shows, by file stem (the vision pick's views).
    """

    scenario: Scenario
    mode: str
    status: RunStatus
    failure: Failure | None
    phases: tuple[PhaseOutcome, ...]
    log: TickLog
    fulcrum: FloatArray
    wall_time_s: float
    facts: Mapping[str, Any] = field(default_factory=dict)
    images: Mapping[str, npt.NDArray[np.uint8]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Freeze the facts and the images' mapping."""
        object.__setattr__(self, "facts", _frozen(self.facts))
        object.__setattr__(self, "images", MappingProxyType(dict(self.images)))

    def phase(self, name: str) -> PhaseOutcome | None:
        """The first outcome named ``name`` (None if there is none)."""
        return next((p for p in self.phases if p.name == name), None)


__all__ = ["Failure", "PhaseOutcome", "PhaseStatus", "RunRecord", "RunStatus"]
