"""Reading ``summary.json`` values and writing them as escaped HTML cells, with their units.

Every value of a summary is optional and may be of any JSON type: the readers here return None
where a value is missing or of the wrong type, and the writers show None as a dash. Every text
from a run's files goes through :func:`text` (``html.escape``).
"""

from __future__ import annotations

import html
from collections.abc import Sequence

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.results.plotting import format_length


def as_dict(value: object) -> dict[str, object]:
    """``value`` if it is a JSON object, else ``{}``."""
    return value if isinstance(value, dict) else {}


def as_number(value: object) -> float | None:
    """``value`` as a float if it is a JSON number (not a boolean), else None."""
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def as_joint_vector(value: object) -> FloatArray | None:
    """``value`` as a float array (7,) if it is a list of 7 numbers, else None."""
    numbers = [as_number(v) for v in value] if isinstance(value, list) else []
    if len(numbers) != 7 or any(v is None for v in numbers):
        return None
    return np.array(numbers, dtype=np.float64)


def text(value: object) -> str:
    """Escaped text of ``value``, a dash for None."""
    return "&ndash;" if value is None else html.escape(str(value))


def sig3(value: float | None, scale: float = 1.0) -> str:
    """``value / scale`` with 3 significant digits (HTML; powers of ten as superscripts)."""
    if value is None or not np.isfinite(value):
        return "&ndash;"
    out = f"{value / scale:#.3g}".rstrip(".")
    if "e" in out:
        mantissa, exponent = out.split("e")
        return f"{mantissa.rstrip('.')}&times;10<sup>{int(exponent)}</sup>"
    return out


def length(value: float | None) -> str:
    """A length [m] in a readable unit (:func:`~trocar.results.plotting.format_length`)."""
    return "&ndash;" if value is None else text(format_length(value))


def millimetres(value: float | None) -> str:
    """A length [m] in mm with 3 significant digits; below 1 µm in a smaller readable unit."""
    if value is None or not np.isfinite(value):
        return "&ndash;"
    return f"{sig3(value, 1e-3)} mm" if abs(value) >= 1e-6 else length(value)


def force(value: float | None) -> str:
    """A force [N] with 3 significant digits, in mN or µN below 0.1 N and 0.1 mN."""
    if value is None or not np.isfinite(value):
        return "&ndash;"
    if value == 0:
        return "0 N"
    if abs(value) >= 0.1:
        return f"{sig3(value)} N"
    return f"{sig3(value, 1e-3)} mN" if abs(value) >= 1e-4 else f"{sig3(value, 1e-6)} µN"


def yes_no(value: object) -> str | None:
    """The words yes or no for a JSON boolean, None for anything else."""
    return None if not isinstance(value, bool) else ("yes" if value else "no")


def count(value: object) -> str | None:
    """A whole number (a JSON number shown without decimals), None for anything else."""
    number = as_number(value)
    return None if number is None else f"{number:.0f}"


def status(value: object) -> str:
    """A run or phase status as a coloured span ("unknown" when it is not a string)."""
    word = text(value if isinstance(value, str) else "unknown")
    return f'<span class="{word}">{word}</span>'


def table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """An HTML table of already escaped header and cell texts."""
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>\n" for row in rows)
    return f"<table><tr>{head}</tr>\n{body}</table>\n"


def quantity_table(title: str, intro: str, rows: Sequence[tuple[str, str | None]]) -> str:
    """A titled two-column table (quantity, value) of the rows whose value is not None.

    Args:
        title: The section's heading (escaped here).
        intro: A paragraph of HTML under the heading ("" for none).
        rows: (label, value) pairs: the label plain text, the value HTML.

    Returns:
        The section, or "" when no row has a value.
    """
    shown = [[text(label), value] for label, value in rows if value is not None]
    if not shown:
        return ""
    paragraph = f"<p>{intro}</p>" if intro else ""
    return f"<h2>{text(title)}</h2>{paragraph}\n" + table(["quantity", "value"], shown)
