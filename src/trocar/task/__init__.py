"""The surgical task: explicit phases, run directories, metrics and abort reasons."""

from trocar.task.run import RunResult, run_scenario

__all__ = ["RunResult", "run_scenario"]
