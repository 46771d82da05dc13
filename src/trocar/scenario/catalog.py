"""The scenarios shipped with trocar, and resolution of a scenario argument to a file."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from trocar.scenario.errors import ScenarioError


def shipped_directory() -> Path:
    """Directory of the shipped scenario files (``trocar/scenarios`` in the package)."""
    return Path(str(files("trocar") / "scenarios"))


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenarios by name (file stem), sorted."""
    return {p.stem: p for p in sorted(shipped_directory().glob("*.toml"))}


def resolve_scenario(argument: str) -> Path:
    """The scenario file an argument names: a path to a TOML file, or a shipped scenario's name.

    Raises:
        ScenarioError: Neither a file nor a shipped name; the message lists the shipped names.
    """
    path = Path(argument)
    if path.is_file():
        return path
    shipped = shipped_scenarios()
    if argument in shipped:
        return shipped[argument]
    names = ", ".join(shipped) or "(none)"
    raise ScenarioError(
        f"no scenario file {argument!r} and no shipped scenario of that name; shipped: {names}"
    )
