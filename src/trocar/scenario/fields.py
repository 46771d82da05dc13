"""Validators of scenario values: each names the dotted key, what was given and what is allowed.

They accept what ``tomllib`` produces (``int``, ``float``, ``bool``, ``str``, lists, dicts) and
what a Python caller passes (numpy arrays and scalars), and return plain validated values: floats,
ints, strings and read-only float64 arrays. ``bool`` is never accepted as a number. Also the
equality of the spec dataclasses that hold arrays.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Iterable, Mapping
from numbers import Integral, Real

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.scenario.errors import ScenarioError


def _kind_of(value: object) -> str:
    """A short description of a value for messages: ``'abc' (str)``."""
    return f"{value!r} ({type(value).__name__})"


def check_keys(
    table: Mapping[str, object], allowed: Iterable[str], key: str, *, note: str = ""
) -> None:
    """Refuse keys of ``table`` that are not in ``allowed``.

    Args:
        table: The table read from the file.
        allowed: Allowed key names, in the order they are listed in the message.
        key: Dotted path of the table (``""`` for the top level).
        note: Said after the table's name, for example ``" for kind 'line'"``.

    Raises:
        ScenarioError: an unknown key; the message lists the allowed keys of the table.
    """
    names = list(allowed)
    for name in table:
        if name not in names:
            where = f"{key}.{name}" if key else name
            table_name = (f"[{key}]" if key else "the top level") + note
            raise ScenarioError(
                f"unknown key {where!r}; allowed keys of {table_name}: {', '.join(names)}",
                key=where,
            )


def table(value: object, key: str) -> Mapping[str, object]:
    """Return ``value`` as a table (mapping with string keys).

    Raises:
        ScenarioError: ``value`` is not a table.
    """
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ScenarioError(f"{key} must be a table, got {_kind_of(value)}", key=key)
    return value


def real(
    value: object,
    key: str,
    *,
    unit: str,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a finite float inside ``[low, high]`` (ends open if asked).

    Args:
        value: An int or float (not bool).
        key: Dotted path used in messages.
        unit: Unit shown in messages, for example ``"m/s"`` (``""``: dimensionless).
        low: Lower bound.
        high: Upper bound.
        low_open: Exclude ``low`` itself.
        high_open: Exclude ``high`` itself.

    Raises:
        ScenarioError: not a real number, not finite, or out of range.
    """
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    if math.isfinite(high):
        where = f" in {left}{low:g}, {high:g}{right}" if math.isfinite(low) else f" <= {high:g}"
    else:
        where = f" {'>' if low_open else '>='} {low:g}" if math.isfinite(low) else ""
    allowed = f"a finite number{where}" + (f" [{unit}]" if unit else "")
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ScenarioError(f"{key} must be {allowed}, got {_kind_of(value)}", key=key)
    number = float(value)
    inside = math.isfinite(number) and (
        (number > low if low_open else number >= low)
        and (number < high if high_open else number <= high)
    )
    if not inside:
        raise ScenarioError(f"{key} must be {allowed}, got {number!r}", key=key)
    return number


def within(
    value: float, key: str, *, unit: str, low: float = -math.inf, high: float = math.inf, why: str
) -> float:
    """Return ``value`` (a valid number already) if it lies in the sensible range ``[low, high]``.

    For bounds past which a value is allowed by its type and sign but is meaningless or breaks the
    simulation; the message says why.

    Args:
        value: The number, already checked by :func:`real`.
        key: Dotted path used in messages.
        unit: Unit shown in messages (``""``: dimensionless).
        low: Smallest sensible value.
        high: Largest sensible value.
        why: Why the range ends there, one clause ("a stiffer wall makes the 1 ms step unstable").

    Raises:
        ScenarioError: ``value`` outside ``[low, high]``.
    """
    if low <= value <= high:
        return value
    bound = f"at most {high:g}" if value > high else f"at least {low:g}"
    shown = f" [{unit}]" if unit else ""
    raise ScenarioError(f"{key} must be {bound}{shown} ({why}), got {value!r}", key=key)


def integer(value: object, key: str, *, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]`` (no upper bound when ``high`` is None).

    Raises:
        ScenarioError: not an integer (a float such as ``72.0`` is refused) or out of range.
    """
    allowed = f"an integer in [{low}, {high}]" if high is not None else f"an integer >= {low}"
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ScenarioError(f"{key} must be {allowed}, got {_kind_of(value)}", key=key)
    number = int(value)
    if number < low or (high is not None and number > high):
        raise ScenarioError(f"{key} must be {allowed}, got {number}", key=key)
    return number


def boolean(value: object, key: str) -> bool:
    """Return ``value`` if it is a bool (``true`` / ``false``).

    Raises:
        ScenarioError: anything else (``0``, ``"yes"`` ...).
    """
    if not isinstance(value, bool | np.bool_):
        raise ScenarioError(f"{key} must be true or false, got {_kind_of(value)}", key=key)
    return bool(value)


def string(value: object, key: str) -> str:
    """Return ``value`` if it is a string.

    Raises:
        ScenarioError: not a string.
    """
    if not isinstance(value, str):
        raise ScenarioError(f"{key} must be a string, got {_kind_of(value)}", key=key)
    return value


def choice(value: object, key: str, allowed: Collection[str]) -> str:
    """Return ``value`` if it is one of the ``allowed`` strings.

    Raises:
        ScenarioError: not a string, or not one of ``allowed`` (all listed).
    """
    options = ", ".join(repr(a) for a in allowed)
    if not isinstance(value, str) or value not in allowed:
        raise ScenarioError(f"{key} must be one of {options}, got {_kind_of(value)}", key=key)
    return value


def vector(
    value: object, key: str, *, unit: str, length: int | None = None, min_length: int = 0
) -> FloatArray:
    """Return ``value`` as a read-only float64 array of finite numbers, shape (n,).

    Args:
        value: A list (or 1-D array) of ints and floats.
        key: Dotted path used in messages; elements are named ``key[i]``.
        unit: Unit shown in messages (``""``: dimensionless).
        length: Required number of elements n (any when None).
        min_length: Fewest elements when ``length`` is None.

    Raises:
        ScenarioError: not an array, wrong length, or an element that is not a finite number.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    count = f"{length}" if length is not None else f"at least {min_length}"
    allowed = f"an array of {count} finite numbers" + (f" [{unit}]" if unit else "")
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"{key} must be {allowed}, got {_kind_of(value)}", key=key)
    if (length is not None and len(value) != length) or len(value) < min_length:
        raise ScenarioError(
            f"{key} must be {allowed}, got {len(value)} elements: {list(value)!r}", key=key
        )
    return frozen([real(v, f"{key}[{i}]", unit=unit) for i, v in enumerate(value)])


class ArrayEquality:
    """``==`` of dataclasses whose fields may hold numpy arrays (compared element-wise)."""

    def __eq__(self, other: object) -> bool:
        """Equal when of the same type with equal fields (arrays: same shape and values)."""
        if type(other) is not type(self):
            return NotImplemented

        def same(a: object, b: object) -> bool:
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                return bool(np.array_equal(a, b))  # type: ignore[arg-type]
            return bool(a == b)

        names = [a.name for a in dataclasses.fields(self)]  # type: ignore[arg-type]
        return all(same(getattr(self, n), getattr(other, n)) for n in names)

    __hash__ = None  # type: ignore[assignment]


def assign(obj: object, name: str, value: object) -> None:
    """Set a field of a frozen dataclass in its ``__post_init__`` (the validated value)."""
    object.__setattr__(obj, name, value)
