"""What a study runs: one :class:`RunSpec` per run, gathered in a :class:`StudySpec`.

A study is a list of independent runs. Each run has an id (its folder under ``runs/``), a
``job`` (what a worker does, see :mod:`trocar.experiments.jobs`), the scenario it starts from,
a seed and parameters: scenario keys by dotted name (``wall.stiffness``) that override the
scenario, and job options (``mode``, ``planner``, a port pose). The spec is written to
``study.toml`` so that the study can be resumed and repeated.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from trocar.errors import TrocarError

#: What a worker does for one run (see :mod:`trocar.experiments.jobs`).
Job = Literal["run", "dry_run", "port"]
JOBS: tuple[Job, ...] = ("run", "dry_run", "port")
#: The studies ``trocar study`` knows.
STUDIES = ("table1", "table2", "ports", "sweep")


class StudyError(TrocarError, ValueError):
    """A study's definition or its directory is not valid (the message names what and why)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a study.

    Attributes:
        run_id: Its name, also its folder under ``runs/`` (letters, digits, ``_ . = -``).
        job: What the worker does: ``run`` (``run_scenario``), ``dry_run`` (every phase planned,
            nothing simulated) or ``port`` (reachability of the target from one port).
        scenario: The scenario it starts from (a shipped name or a TOML path).
        seed: The scenario's seed for this run.
        overrides: Scenario keys by dotted name and their values (read-only).
        options: Options of the job (``mode``, ``planner``, ``port``...; read-only).
    """

    run_id: str
    job: Job
    scenario: str
    seed: int
    overrides: Mapping[str, Any] = field(default_factory=dict)
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Freeze the mappings and check the job."""
        if self.job not in JOBS:
            raise StudyError(f"job must be one of {', '.join(JOBS)}, got {self.job!r}")
        object.__setattr__(self, "overrides", MappingProxyType(dict(self.overrides)))
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (the table ``runs.<run_id>`` of ``study.toml``)."""
        return {
            "job": self.job,
            "scenario": self.scenario,
            "seed": self.seed,
            "overrides": dict(self.overrides),
            "options": dict(self.options),
        }


@dataclass(frozen=True)
class StudySpec:
    """A study: its kind, its runs and the options it was defined with.

    Attributes:
        name: ``table1``, ``table2``, ``ports`` or ``sweep``.
        runs: The runs, in order.
        options: What the user asked for (runs, seed, key and values, ...), for the record.
    """

    name: str
    runs: tuple[RunSpec, ...]
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the name and that run ids are unique."""
        if self.name not in STUDIES:
            raise StudyError(f"study must be one of {', '.join(STUDIES)}, got {self.name!r}")
        ids = [r.run_id for r in self.runs]
        if len(set(ids)) != len(ids):
            raise StudyError(f"run ids of study {self.name} are not unique")
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (the tables of ``study.toml``)."""
        return {
            "study": {"name": self.name, **dict(self.options)},
            "runs": {r.run_id: r.to_dict() for r in self.runs},
        }


def study_from_dict(data: Mapping[str, Any]) -> StudySpec:
    """The :class:`StudySpec` of :meth:`StudySpec.to_dict` (``study.toml`` read back)."""
    try:
        head = dict(data["study"])
        name = head.pop("name")
        runs = tuple(
            RunSpec(
                run_id=str(run_id),
                job=r["job"],
                scenario=str(r["scenario"]),
                seed=int(r["seed"]),
                overrides=r.get("overrides", {}),
                options=r.get("options", {}),
            )
            for run_id, r in data["runs"].items()
        )
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise StudyError(f"study.toml is not a study definition: {error!r}") from error
    return StudySpec(name=name, runs=runs, options=head)


def parse_value(text: str) -> Any:
    """A value given on the command line, as TOML or else as the text itself.

    ``500``, ``0.5``, ``true``, ``[0, 1]`` and ``"F3"`` are TOML values; ``F3`` is not, and is
    taken as the string.
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sweep(argument: str) -> tuple[str, tuple[Any, ...]]:
    """``KEY=V1,V2,...`` as the key and its values (each :func:`parse_value`).

    Raises:
        StudyError: No ``=``, an empty key or no value.
    """
    key, sep, values = argument.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise StudyError(
            f"sweep needs KEY=V1,V2,... (for example wall.stiffness=100,500,2000), got {argument!r}"
        )
    parts = _split_values(values)
    if any(not p.strip() for p in parts):
        raise StudyError(f"sweep {key}: an empty value in {values!r}")
    return key, tuple(parse_value(p.strip()) for p in parts)


def _split_values(values: str) -> list[str]:
    """Split on commas outside brackets and quotes (``[0, 0, -0.1],[0, 0, -0.12]``)."""
    parts, depth, quote, current = [], 0, "", ""
    for c in values:
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c == "[":
            depth += 1
        elif c == "]":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(current)
            current = ""
            continue
        current += c
    parts.append(current)
    return parts


__all__ = [
    "JOBS",
    "STUDIES",
    "Job",
    "RunSpec",
    "StudyError",
    "StudySpec",
    "parse_sweep",
    "parse_value",
    "study_from_dict",
]
