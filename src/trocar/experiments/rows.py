"""Rows of ``results.parquet``: a run's summary flattened, and the table of all rows.

Every scalar of a run's ``summary.json`` becomes a column named by its dotted path
(``rcm.pivoting.mean_m``); lists and the reference blocks (``limits``, ``paper``, ``columns``)
are left out; the phase table becomes ``plan.<phase>.planning_time_s``, ``plan.<phase>.status``
and ``plan.<phase>.duration_s`` (a phase that occurs twice, such as ``still``, gets ``still_2``
for its second row).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

#: Blocks of a summary that are references or inputs, not results of the run.
SKIPPED = frozenset({"limits", "paper", "columns", "phases", "rows"})


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The scalars (numbers, strings, booleans, None) of nested mappings by dotted key."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        elif value is None or isinstance(value, (bool, int, float, str)):
            out[name] = value
    return out


def phase_columns(rows: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """``plan.<name>.planning_time_s``, ``.status`` and ``.duration_s`` of each phase row."""
    out: dict[str, Any] = {}
    seen: dict[str, int] = {}
    for row in rows:
        name = str(row.get("name"))
        seen[name] = seen.get(name, 0) + 1
        key = name if seen[name] == 1 else f"{name}_{seen[name]}"
        for field in ("planning_time_s", "status", "duration_s"):
            out[f"plan.{key}.{field}"] = row.get(field)
    return out


def summary_row(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A run's summary as one flat row (see the module docstring)."""
    kept = {k: v for k, v in summary.items() if k not in SKIPPED}
    return {**flatten(kept), **phase_columns(summary.get("phases") or summary.get("rows") or [])}


def table_columns(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """Columns of equal length from rows with different keys (missing cells None).

    A column is float when it holds numbers only (bools stay bools, ints become floats except in
    ``seed``), else text (every non-None cell as ``str``), so Parquet gets one type per column.
    """
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    columns: dict[str, list[Any]] = {}
    for name in names:
        cells = [row.get(name) for row in rows]
        present = [c for c in cells if c is not None]
        if all(isinstance(c, bool) for c in present):
            columns[name] = cells
        elif all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in present):
            kind = int if name == "seed" else float
            columns[name] = [None if c is None else kind(c) for c in cells]
        else:
            columns[name] = [None if c is None else str(c) for c in cells]
    return columns


__all__ = ["flatten", "phase_columns", "summary_row", "table_columns"]
