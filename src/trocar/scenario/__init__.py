"""Scenario files: TOML validated into frozen dataclasses, and written back resolved.

- :func:`load_scenario` (a file), :func:`scenario_from_text`, :func:`parse_scenario` (tables
  from ``tomllib``): build a :class:`Scenario`, every default filled in, every value checked.
- :class:`Scenario` and its parts :class:`PortSpec`, :class:`InstrumentSpec`,
  :class:`MotionSpec`, :class:`WallSpec`, :class:`PlannerSpec` (:mod:`~trocar.scenario.schema`);
  :meth:`Scenario.to_toml` writes the resolved file (:mod:`~trocar.scenario.toml_writer`).
- :class:`ScenarioError`: the one error, naming the dotted key, what was given and what is
  allowed.
- :func:`resolve_scenario`, :func:`shipped_scenarios` (:mod:`~trocar.scenario.catalog`): a
  scenario argument (file or shipped name) to its file.
"""

from trocar.scenario.catalog import resolve_scenario, shipped_scenarios
from trocar.scenario.errors import ScenarioError
from trocar.scenario.loader import (
    TOP_LEVEL_KEYS,
    load_scenario,
    parse_scenario,
    scenario_from_text,
)
from trocar.scenario.schema import (
    PORT_CHOICES,
    InstrumentSpec,
    MotionSpec,
    PlannerSpec,
    PortSpec,
    Scenario,
    WallSpec,
)
from trocar.scenario.toml_writer import dumps

__all__ = [
    "PORT_CHOICES",
    "TOP_LEVEL_KEYS",
    "InstrumentSpec",
    "MotionSpec",
    "PlannerSpec",
    "PortSpec",
    "Scenario",
    "ScenarioError",
    "WallSpec",
    "dumps",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario",
    "scenario_from_text",
    "shipped_scenarios",
]
