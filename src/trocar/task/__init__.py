"""The surgical task: phases (one file each), their runner, one typed run record and its writer.

- :func:`run_scenario`: the main job (a run directory from a scenario).
- :mod:`trocar.task.phase`: the :class:`~trocar.task.phase.Phase` protocol and the runner.
- :mod:`trocar.task.phases`: the phases of the physics task.
- :mod:`trocar.task.record`: :class:`~trocar.task.record.PhaseOutcome` and
  :class:`~trocar.task.record.RunRecord`.
- :mod:`trocar.task.writer`: the run directory's files from a record.
"""

from trocar.task.run import RunResult, run_scenario

__all__ = ["RunResult", "run_scenario"]
