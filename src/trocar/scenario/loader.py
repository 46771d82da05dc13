"""Read scenario files: TOML (stdlib ``tomllib``) into a validated :class:`Scenario`.

The file's tables are ``port``, ``instrument``, ``path`` (with an optional ``path.roll``),
``motion``, ``wall``, ``planner``, ``pick``, ``table`` (with ``[[table.instruments]]``),
``camera`` (:mod:`trocar.scenario.table`), ``rcm_loop``, ``safety`` and ``faults`` (its
sub-tables ``[faults.<name>]``, :mod:`trocar.scenario.faults`), plus the top-level ``name``,
``description`` and ``seed``
(see :class:`~trocar.scenario.schema.Scenario` and its parts for the keys, units and ranges).
Every key may be left out for its default; a ``[path]`` without keys (but perhaps a
``[path.roll]``) is the paper's RP3b line. An
unknown key, a missing required key or a bad value raises one
:class:`~trocar.scenario.errors.ScenarioError` naming the dotted key (``motion.tip_speed``),
what was given and what is allowed (for an unknown key, the allowed keys of its table).

``[path]`` holds ``kind`` (default ``"line"``, one of :data:`trocar.rcm.paths.PATH_TYPES`) and
that class's constructor arguments, passed to :func:`trocar.rcm.paths.path_from_description`.
``[path.roll]`` holds ``kind = "constant"`` (key ``roll``, default 0), ``"linear"`` (``roll0``,
``roll1``) or ``"piecewise"`` (``s_knots``, ``rolls``), all in [rad].
"""

from __future__ import annotations

import inspect
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from trocar.errors import TrocarError
from trocar.rcm.paths import PATH_TYPES, RollProfile, TipPath, path_from_description, rp3b_line
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError
from trocar.scenario.faults import parse_faults
from trocar.scenario.port import PORT_SOURCES
from trocar.scenario.safety import RcmLoopSpec, SafetySpec, parse_table
from trocar.scenario.schema import (
    PORT_CHOICES,
    InstrumentSpec,
    MotionSpec,
    PlannerSpec,
    PortSpec,
    Scenario,
    WallSpec,
)
from trocar.scenario.table import CameraSpec, PickSpec, table_from_dict

#: Keys of the top level of a scenario file.
TOP_LEVEL_KEYS = (
    "name",
    "description",
    "seed",
    "port",
    "instrument",
    "path",
    "motion",
    "wall",
    "planner",
    "pick",
    "table",
    "camera",
    "rcm_loop",
    "safety",
    "faults",
)
#: Keys of ``[port]``; ``position``, ``rotation_x`` and ``quaternion_wxyz`` only for
#: ``name = "custom"``; ``source`` (``"known"`` or ``"vision"``) for any port.
PORT_KEYS = ("name", "position", "rotation_x", "quaternion_wxyz", "source")
#: Largest sensible tool roll [rad]: the wrist (joint 7) turns +-175 deg, so no arm follows a
#: roll of more than a turn.
MAX_ROLL = 2.0 * math.pi
#: Keys of ``[path.roll]`` besides ``kind``, by kind, and their defaults (None: required).
ROLL_KEYS: dict[str, dict[str, float | None]] = {
    "constant": {"roll": 0.0},
    "linear": {"roll0": None, "roll1": None},
    "piecewise": {"s_knots": None, "rolls": None},
}


def _port(value: object) -> PortSpec:
    table = dict(f.table(value, "port"))
    f.check_keys(table, PORT_KEYS, "port")
    source = f.choice(table.pop("source", "known"), "port.source", PORT_SOURCES)
    return replace(_port_pose(table), source=source)


def _port_pose(table: dict[str, object]) -> PortSpec:
    name = f.choice(table.get("name", "F2"), "port.name", PORT_CHOICES)
    if name != "custom":
        for key in PORT_KEYS[1:-1]:
            if key in table:
                raise ScenarioError(
                    f"port.{key} is only allowed with port.name = 'custom' (port {name!r} has "
                    "the scene's pose); remove it or set port.name = 'custom'",
                    key=f"port.{key}",
                )
        return PortSpec.named(name)
    if "position" not in table:
        raise ScenarioError(
            "port.position is required for port.name = 'custom': the trocar point [x, y, z] "
            "in the world [m]",
            key="port.position",
        )
    return PortSpec.custom(
        table["position"],
        rotation_x=table.get("rotation_x"),
        quaternion_wxyz=table.get("quaternion_wxyz"),
    )


def _spec(cls: type[Any], value: object, key: str) -> Any:
    """Build a flat spec dataclass from its table: the keys are the field names."""
    table = f.table(value, key)
    f.check_keys(table, [a.name for a in fields(cls)], key)
    return cls(**table)


def _roll_value(value: object, key: str) -> float:
    """A roll [rad] within +-:data:`MAX_ROLL`."""
    why = "the wrist turns +-175 deg"
    number = f.real(value, key, unit="rad")
    return f.within(number, key, unit="rad", low=-MAX_ROLL, high=MAX_ROLL, why=why)


def _roll(value: object) -> RollProfile:
    table = f.table(value, "path.roll")
    kind = f.choice(table.get("kind", "constant"), "path.roll.kind", tuple(ROLL_KEYS))
    keys = ROLL_KEYS[kind]
    f.check_keys(table, ["kind", *keys], "path.roll", note=f" for kind {kind!r}")
    for name, default in keys.items():
        if default is None and name not in table:
            raise ScenarioError(
                f"path.roll.{name} is required for path.roll.kind = {kind!r} (keys: "
                f"{', '.join(keys)})",
                key=f"path.roll.{name}",
            )
    if kind == "constant":
        return RollProfile.constant(_roll_value(table.get("roll", 0.0), "path.roll.roll"))
    if kind == "linear":
        roll0 = _roll_value(table["roll0"], "path.roll.roll0")
        return RollProfile.linear(roll0, _roll_value(table["roll1"], "path.roll.roll1"))
    s_knots = f.vector(table["s_knots"], "path.roll.s_knots", unit="", min_length=2)
    rolls = f.vector(table["rolls"], "path.roll.rolls", unit="rad", min_length=2)
    for i, value in enumerate(rolls.tolist()):
        _roll_value(value, f"path.roll.rolls[{i}]")
    try:
        return RollProfile.piecewise(s_knots, rolls)
    except TrocarError as error:
        raise ScenarioError(f"path.roll: {error}", key="path.roll") from error


def _path(value: object) -> tuple[TipPath, RollProfile]:
    table = dict(f.table({} if value is None else value, "path"))
    roll = _roll(table.pop("roll", {}))
    if not table:
        return rp3b_line(), roll
    kind = f.choice(table.get("kind", "line"), "path.kind", sorted(PATH_TYPES))
    table["kind"] = kind
    parameters = inspect.signature(PATH_TYPES[kind].__init__).parameters
    names = [name for name in parameters if name != "self"]
    f.check_keys(table, ["kind", *names, "roll"], "path", note=f" for kind {kind!r}")
    for name in names:
        if parameters[name].default is inspect.Parameter.empty and name not in table:
            required = [n for n in names if parameters[n].default is inspect.Parameter.empty]
            raise ScenarioError(
                f"path.{name} is required for path.kind = {kind!r} (required keys: "
                f"{', '.join(required)}; all keys: kind, {', '.join(names)}, roll)",
                key=f"path.{name}",
            )
    try:
        return path_from_description(table), roll
    except (TrocarError, ValueError, TypeError) as error:
        text = str(error)
        first = text.split(" ", 1)[0]
        if first in names:
            raise ScenarioError(f"path.{text}", key=f"path.{first}") from error
        raise ScenarioError(f"path ({kind}): {text}", key="path") from error


def parse_scenario(data: Mapping[str, object], *, name: str = "scenario") -> Scenario:
    """Validate the tables of a scenario (as ``tomllib`` returns them) into a :class:`Scenario`.

    Args:
        data: The top-level table.
        name: The name used when ``data`` has no ``name`` key (the file stem for files).

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: an unknown or missing key or a bad value (the message names its dotted
            path, what was given and what is allowed).
    """
    top = f.table(data, "the scenario")
    f.check_keys(top, TOP_LEVEL_KEYS, "")
    port = _port(top.get("port", {}))
    instrument = _spec(InstrumentSpec, top.get("instrument", {}), "instrument")
    path, roll = _path(top.get("path"))
    motion = _spec(MotionSpec, top.get("motion", {}), "motion")
    wall = _spec(WallSpec, top.get("wall", {}), "wall")
    planner = _spec(PlannerSpec, top.get("planner", {}), "planner")
    pick = _spec(PickSpec, top.get("pick", {}), "pick")
    table = table_from_dict(top.get("table", {}))
    camera = _spec(CameraSpec, top.get("camera", {}), "camera")
    rcm_loop = parse_table(RcmLoopSpec, top.get("rcm_loop", {}), "rcm_loop")
    safety = parse_table(SafetySpec, top.get("safety", {}), "safety")
    faults = parse_faults(top.get("faults", {}))
    scenario_name: Any = top.get("name", name)
    description: Any = top.get("description", "")
    seed: Any = top.get("seed", 0)
    try:
        return Scenario(
            name=scenario_name,
            description=description,
            seed=seed,
            port=port,
            instrument=instrument,
            path=path,
            roll=roll,
            motion=motion,
            wall=wall,
            planner=planner,
            pick=pick,
            table=table,
            camera=camera,
            rcm_loop=rcm_loop,
            safety=safety,
            faults=faults,
        )
    except ScenarioError as error:
        if error.key == "name" and "name" not in top:
            raise ScenarioError(
                f"{error} (the default name, as the file has no name key; add one)", key="name"
            ) from error
        raise


def scenario_from_text(text: str, *, name: str = "scenario") -> Scenario:
    """Parse TOML text into a :class:`Scenario`.

    Args:
        text: The TOML document.
        name: The name used when the text has no ``name`` key.

    Raises:
        ScenarioError: a TOML syntax error (with tomllib's line and column) or any error of
            :func:`parse_scenario`.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"invalid TOML: {error}") from error
    return parse_scenario(data, name=name)


def load_scenario(source: str | os.PathLike[str]) -> Scenario:
    """Load a scenario file.

    Args:
        source: Path of a ``.toml`` file; its stem is the default name. A ``str`` that holds a
            newline is taken as TOML text instead (no path holds one), so
            ``load_scenario(scenario.to_toml())`` works.

    Returns:
        The resolved scenario.

    Raises:
        ScenarioError: the file is missing or unreadable, not UTF-8, not valid TOML (the message
            has the file name and tomllib's line and column), or its content is invalid (the
            message starts with the file name and names the dotted key).
    """
    if isinstance(source, str) and "\n" in source:
        return scenario_from_text(source)
    path = Path(source)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError as error:
        raise ScenarioError(f"scenario file {str(path)!r} not found") from error
    except OSError as error:
        raise ScenarioError(f"cannot read scenario file {str(path)!r}: {error}") from error
    except UnicodeDecodeError as error:
        raise ScenarioError(f"scenario file {str(path)!r} is not UTF-8 text: {error}") from error
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: invalid TOML: {error}") from error
    try:
        return parse_scenario(data, name=path.stem)
    except ScenarioError as error:
        raise ScenarioError(f"{path}: {error}", key=error.key) from error
