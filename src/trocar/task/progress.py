"""What a run reports while it goes: the :class:`Progress` protocol and its tick monitor.

A run (:func:`~trocar.task.run.run_scenario`) tells a ``Progress`` when each phase ends (its
:class:`~trocar.task.record.PhaseOutcome`) and, in physics, every tick that runs (through
:class:`ProgressMonitor`, a monitor of the tick loop that never stops it and is checked after
the others, so that it does not see a tick another monitor stops). What to show, and how
often, is the progress object's business (the CLI's live display throttles itself); the calls
are cheap and must stay so.
"""

from __future__ import annotations

from typing import Protocol

from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.task.record import PhaseOutcome


class Progress(Protocol):
    """Receives what a run does, as it does it."""

    def phase_ended(self, outcome: PhaseOutcome) -> None:
        """A phase ended (any status); for a phase with sub-phases, called once per part."""
        ...

    def tick(self, sample: WorldSample, previous: Command | None) -> None:
        """A control tick is about to run (its sample; the last tick's command, with its phase)."""
        ...


class ProgressMonitor:
    """A monitor of the tick loop that passes every tick to a :class:`Progress` and never stops it.

    Args:
        progress: Where the ticks go.
    """

    name = "progress"

    def __init__(self, progress: Progress) -> None:
        """Keep the progress object."""
        self.progress = progress

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """Hand the tick on; never a reason to stop."""
        self.progress.tick(sample, previous)
        return None


__all__ = ["Progress", "ProgressMonitor"]
