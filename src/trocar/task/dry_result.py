"""The result of a dry run (:func:`~trocar.task.dry_run.dry_run`): its rows and what it found."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from trocar.planning.pivot_task import PHASES
from trocar.task.rundir import plain

#: The rows of a dry run, in order: the rows of a physics run's summary.
ROWS = ("home", "pick", "transport", *PHASES, "place", "home")

RowStatus = Literal["success", "failed", "skipped"]


@dataclass(frozen=True)
class DryRunResult:
    """The planned task: one row per phase of the physics run, and what the planners found.

    Attributes:
        success: Whether every phase planned.
        reason: Why not: the failed phase's reason ("" on success).
        failure_phase: The name of the row that failed (None on success).
        rows: One per row of :data:`ROWS`, read-only mappings with ``name``, ``status``
            (``success``, ``failed`` or ``skipped``), ``planning_time_s`` [s], ``duration_s``
            (the planned duration [s]; 0 for a row not planned) and ``reason`` ("" on success).
        planning_time_s: Total planning time of the rows [s] (the free-space re-checks not
            included, as in a physics run's summary).
        duration_s: Total planned duration [s] (the hand's closing not included).
        wall_time_s: Wall time of :func:`dry_run` [s], the kernels' warm-up included.
        facts: What the planners found, JSON-ready (read-only): ``grasp`` (arm angle, elbow
            configuration, joint-limit margin), ``X_EI`` (the nominal tool-in-hand transform),
            ``tip_roll_rad`` (the roll chosen), ``planner`` (the pivot's gc, arm angles and
            objective), ``place``, ``free_space`` (one block per move), ``manipulability``
            (at home, the lift, the approach start and above the place) and
            ``kernel_warmup_s``.
    """

    success: bool
    reason: str
    failure_phase: str | None
    rows: tuple[Mapping[str, Any], ...]
    planning_time_s: float
    duration_s: float
    wall_time_s: float
    facts: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Freeze the rows and the facts."""
        object.__setattr__(self, "rows", tuple(MappingProxyType(dict(r)) for r in self.rows))
        object.__setattr__(self, "facts", MappingProxyType(dict(self.facts)))

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-ready values (``rows`` a list of dicts)."""
        return {
            "success": self.success,
            "reason": self.reason,
            "failure_phase": self.failure_phase,
            "rows": [dict(r) for r in self.rows],
            "planning_time_s": self.planning_time_s,
            "duration_s": self.duration_s,
            "wall_time_s": self.wall_time_s,
            "facts": plain(dict(self.facts)),
        }


class Rows:
    """The rows planned so far; the first failure ends the plan and skips the rest."""

    def __init__(self) -> None:
        """Start with no rows."""
        self.rows: list[dict[str, Any]] = []
        self.failed: dict[str, Any] | None = None

    def add(
        self,
        name: str,
        status: RowStatus = "success",
        *,
        reason: str = "",
        planning_time_s: float = 0.0,
        duration_s: float = 0.0,
    ) -> bool:
        """Add a row; False once a row failed."""
        row = {
            "name": name,
            "status": status,
            "planning_time_s": float(planning_time_s),
            "duration_s": float(duration_s),
            "reason": reason,
        }
        self.rows.append(row)
        if status == "failed" and self.failed is None:
            self.failed = row
        return self.failed is None

    def finish(self) -> list[dict[str, Any]]:
        """All rows of :data:`ROWS`: the ones after the failure skipped, with its reason."""
        if self.failed is not None:
            why = f"not run: {self.failed['name']} failed: {self.failed['reason']}"
            for row in self.rows[self.rows.index(self.failed) + 1 :]:
                row.update(status="skipped", duration_s=0.0, reason=why)
            for name in ROWS[len(self.rows) :]:
                self.add(name, "skipped", reason=why)
        return self.rows


__all__ = ["ROWS", "DryRunResult", "RowStatus", "Rows"]
