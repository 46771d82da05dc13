"""A small TOML writer for the value types of scenarios (``tomllib`` only reads).

Supported values: tables (mappings with string keys, written as ``[a.b]`` sections after the
table's own keys), strings, ints, floats, bools, and arrays of these or of arrays (written inline;
an array of arrays gets one row per line). numpy arrays and scalars are converted to their Python
values. Floats are written with ``repr``, the shortest text that reads back to the same float, so
``tomllib.loads(dumps(d)) == d`` bit for bit for finite floats (``inf`` and ``nan`` are written as
TOML's ``inf`` and ``nan``). A table inside an array (``[[table.instruments]]`` in a file) is
written as an inline table of an inline array. ``None`` has no place in a scenario and is
refused.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

import numpy as np

from trocar.scenario.errors import ScenarioError

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\b": "\\b"}
_ESCAPES["\f"] = "\\f"


def _key(name: str) -> str:
    """A key as TOML text: bare when it can be, else a quoted string."""
    return name if _BARE_KEY.fullmatch(name) else _string(name)


def _string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for char in text:
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _float(number: float) -> str:
    if math.isnan(number):
        return "nan"
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    return repr(number)


def _plain(value: object) -> object:
    """Return numpy arrays and scalars as Python values, everything else unchanged."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _value(value: object, where: str) -> str:
    """One value (not a table) as inline TOML text."""
    value = _plain(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        pairs = [f"{_key(str(k))} = {_value(v, f'{where}.{k}')}" for k, v in value.items()]
        return "{" + ", ".join(pairs) + "}"
    if isinstance(value, Sequence) and not isinstance(value, bytes | bytearray):
        items = [_value(v, f"{where}[{i}]") for i, v in enumerate(value)]
        nested = any(
            isinstance(_plain(v), Sequence | Mapping) and not isinstance(v, str) for v in value
        )
        if nested and len(items) > 1:
            return "[\n" + "".join(f"    {item},\n" for item in items) + "]"
        return "[" + ", ".join(items) + "]"
    raise ScenarioError(
        f"cannot write {where} = {value!r} ({type(value).__name__}) as TOML: allowed are "
        "tables, strings, ints, floats, bools and arrays of these",
        key=where,
    )


def _is_table(value: object) -> bool:
    return isinstance(value, Mapping)


def _section(lines: list[str], table: Mapping[str, object], prefix: str) -> None:
    """Append the keys of ``table``, then its sub-tables as ``[prefix.name]`` sections."""
    for name, value in table.items():
        if not isinstance(name, str):
            raise ScenarioError(f"TOML keys must be strings, got {name!r} in [{prefix}]")
        if not _is_table(value):
            lines.append(f"{_key(name)} = {_value(value, f'{prefix}.{name}' if prefix else name)}")
    for name, value in table.items():
        if isinstance(value, Mapping):
            header = f"{prefix}.{_key(name)}" if prefix else _key(name)
            lines.extend(["", f"[{header}]"])
            _section(lines, value, header)


def dumps(data: Mapping[str, object]) -> str:
    """Write a mapping as a TOML document.

    Args:
        data: The top-level table: string keys; values as described in the module docstring.

    Returns:
        The TOML text, ending with a newline; ``tomllib.loads`` of it equals ``data`` (with numpy
        values as their Python equivalents and tuples as lists).

    Raises:
        ScenarioError: a value of a type TOML cannot hold here (the message names its key).
    """
    lines: list[str] = []
    _section(lines, data, "")
    return "\n".join(lines).lstrip("\n") + "\n"
