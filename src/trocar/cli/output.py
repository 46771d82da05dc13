"""The ``--json`` output of the CLI's commands: strict JSON on stdout.

Python's ``json.dumps`` writes NaN and infinity as the bare words ``NaN`` and ``Infinity``, which
strict JSON readers (``jq``, JavaScript's ``JSON.parse``, Rust's serde) reject. Every command's
``--json`` goes through :func:`echo_json`, which writes them as ``null`` (the run directory's
files do the same, :func:`trocar.task.rundir.plain`) and converts numpy values.
"""

from __future__ import annotations

import json
from typing import Any

import typer

from trocar.task.rundir import plain


def json_text(value: Any) -> str:
    """``value`` as indented strict JSON (numpy values converted, NaN and infinity as null)."""
    return json.dumps(plain(value), indent=2, allow_nan=False)


def echo_json(value: Any) -> None:
    """Print ``value`` on stdout as :func:`json_text`."""
    typer.echo(json_text(value))


__all__ = ["echo_json", "json_text"]
