"""Phases and their runner.

A :class:`Phase` has a name and a ``run(ctx) -> PhaseOutcome``; :func:`run_phases` runs an ordered
list of them on one context, stops at the first that does not succeed, marks the rest skipped
(one row per name they would have logged) and joins the tick logs of those that ran. A phase that
fails returns its outcome (an expected failure is a result); an exception is an error of the run.

:func:`outcome` builds a phase's outcome from the log of its ticks, and :func:`loop_status` maps
the stop of a tick loop (a monitor's trip) to an aborted outcome.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from trocar.sim.loop import LoopResult, TickLog, empty_log, join_logs
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.record import PhaseOutcome, PhaseStatus

C = TypeVar("C", contravariant=True)
Ctx = TypeVar("Ctx")


class Phase(Protocol[C]):
    """One step of the task."""

    @property
    def name(self) -> str:
        """The phase's name."""
        ...

    @property
    def rows(self) -> tuple[str, ...]:
        """The names of the summary rows it produces (its own name, or its sub-phases')."""
        ...

    def run(self, ctx: C) -> PhaseOutcome:
        """Run the phase on the shared context and say how it went."""
        ...


@dataclass(frozen=True)
class PhasesResult(Generic[Ctx]):
    """The outcomes of a phase list and their joined log.

    Attributes:
        outcomes: One per phase, in order; the ones after the first that did not succeed are
            ``skipped``.
        log: The ticks of every phase that ran, in order.
        failed: The first outcome that did not succeed (None when all did).
    """

    outcomes: tuple[PhaseOutcome, ...]
    log: TickLog
    failed: PhaseOutcome | None


def run_phases(
    phases: Sequence[Phase[Ctx]],
    ctx: Ctx,
    *,
    on_outcome: Callable[[PhaseOutcome], None] | None = None,
) -> PhasesResult[Ctx]:
    """Run ``phases`` in order on ``ctx`` (see the module docstring).

    An exception (or an interrupt) raised in a phase passes through with the phase's name in its
    ``phase`` attribute and the outcomes of the phases before it in its ``outcomes`` attribute,
    so that the run directory can say where it happened and keep what ran.

    Args:
        phases: The phases, in order.
        ctx: The context they share.
        on_outcome: Told each row as its phase ends (the parts of a phase with parts).
    """
    outcomes: list[PhaseOutcome] = []
    failed: PhaseOutcome | None = None
    for index, phase in enumerate(phases):
        try:
            result = phase.run(ctx)
        except BaseException as error:
            error.phase = phase.name  # type: ignore[attr-defined]
            error.outcomes = tuple(outcomes)  # type: ignore[attr-defined]
            raise
        outcomes.append(result)
        if on_outcome is not None:
            for row in result.parts or (result,):
                on_outcome(row)
        if not result.ok:
            failed = result
            part = next((p for p in result.parts if not p.ok), result)
            why = f"not run: {part.name} {result.status}: {part.reason}"
            outcomes += skipped(phases[index + 1 :], why)
            break
    log = join_logs([result.log for result in outcomes])
    return PhasesResult(outcomes=tuple(outcomes), log=log, failed=failed)


def skipped(phases: Sequence[Phase[Any]], why: str) -> list[PhaseOutcome]:
    """Skipped outcomes of ``phases`` (one part per row of a phase with several), for ``why``."""
    out = []
    for phase in phases:
        parts: tuple[PhaseOutcome, ...] = ()
        if phase.rows != (phase.name,):
            parts = tuple(
                PhaseOutcome(name=row, status="skipped", reason=why) for row in phase.rows
            )
        out.append(PhaseOutcome(name=phase.name, status="skipped", reason=why, parts=parts))
    return out


def outcome(
    name: str,
    log: TickLog | None = None,
    *,
    status: PhaseStatus = "success",
    reason: str = "",
    planning_time_s: float = 0.0,
    note: str = "",
    facts: Mapping[str, Any] | None = None,
    parts: tuple[PhaseOutcome, ...] = (),
) -> PhaseOutcome:
    """The outcome of a phase whose ticks are ``log`` (start, duration and samples from it).

    Without a log the phase ran no tick (e.g. its planning failed).
    """
    log = empty_log() if log is None else log
    return PhaseOutcome(
        name=name,
        status=status,
        reason=reason,
        planning_time_s=planning_time_s,
        start_s=float(log["t"][0]) if log.n else None,
        duration_s=log.n * CONTROL_PERIOD,
        samples=log.n,
        note=note,
        facts=facts or {},
        parts=parts,
        log=log,
    )


#: Monitors whose stop is an expected failure of the task rather than a safety abort.
FAILING_MONITORS = frozenset({"instrument_lost"})


def loop_status(result: LoopResult) -> tuple[PhaseStatus, str]:
    """How a phase whose ticks ran in ``result`` ends: success, or the stop of a monitor.

    A stop is ``aborted`` (a safety monitor), or ``failed`` for the monitors of
    :data:`FAILING_MONITORS` (the instrument left the hand).
    """
    if result.stop is None:
        return "success", ""
    stop = result.stop
    status: PhaseStatus = "failed" if stop.monitor in FAILING_MONITORS else "aborted"
    return status, f"{stop.monitor} at t = {stop.sample.t:.3f} s: {stop.reason}"


__all__ = ["Phase", "PhasesResult", "loop_status", "outcome", "run_phases", "skipped"]
