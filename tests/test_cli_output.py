"""The CLI's --json output is strict JSON: NaN and infinity as null, numpy values converted."""

from __future__ import annotations

import json
from typing import NoReturn

import numpy as np
import pytest

from trocar.cli.output import json_text


def refuse(word: str) -> NoReturn:
    raise ValueError(f"not strict JSON: {word}")


def strict(text: str) -> object:
    """Parse as a strict reader does (``NaN``, ``Infinity`` and ``-Infinity`` refused)."""
    return json.loads(text, parse_constant=refuse)


def test_non_finite_values_become_null_and_numpy_values_plain_numbers() -> None:
    value = {
        "nan": float("nan"),
        "inf": float("inf"),
        "row": np.array([1.5, np.nan, -np.inf]),
        "n": np.int64(3),
        "x": np.float32(0.25),
        "nested": [{"t": (np.float64(2.0), float("-inf"))}],
    }
    assert strict(json_text(value)) == {
        "nan": None,
        "inf": None,
        "row": [1.5, None, None],
        "n": 3,
        "x": 0.25,
        "nested": [{"t": [2.0, None]}],
    }


def test_the_strict_reader_of_this_test_refuses_what_plain_json_dumps_writes() -> None:
    with pytest.raises(ValueError, match="not strict JSON: NaN"):
        strict(json.dumps({"wait_s": float("nan")}))
