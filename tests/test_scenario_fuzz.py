"""Random and malformed scenario files: each is accepted, or refused with one message naming a key.

Three sources of input, all fed to :func:`~trocar.scenario.scenario_from_text`:

- random text (mostly invalid TOML);
- random TOML documents: scenario keys and made-up ones, any TOML value (wrong types, NaN,
  infinities, huge and negative numbers, dates, unicode, empty tables, nested arrays and tables);
- the shipped scenarios with one key replaced, deleted or joined by an unknown one.

Nothing but a :class:`~trocar.scenario.ScenarioError` may escape, its message must name its key,
and an accepted scenario must write itself back to an equal one. A few accepted variations of rp3b
(one number scaled, by factors from 0 to 1e300, or negated) are dry-run
(:func:`~trocar.task.dry_run.dry_run`): it must return a result, never raise. A numpy overflow or
an invalid value (a ``RuntimeWarning``) fails the tests too: it is how a value that passed the
checks but breaks the arithmetic shows.
"""

from __future__ import annotations

import json
import math
from datetime import date, datetime
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trocar.planning.freespace import FreeSpaceOptions
from trocar.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_text,
    shipped_scenarios,
)
from trocar.task.dry_run import ROWS, DryRunResult, dry_run

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

SHIPPED = {name: load_scenario(path).to_dict() for name, path in shipped_scenarios().items()}


def dotted_keys(value: Any, prefix: str = "") -> list[str]:
    """Every dotted key under ``value`` (``motion.start_q[3]`` for array elements)."""
    if isinstance(value, dict):
        return [prefix] * bool(prefix) + [
            key
            for name, inner in value.items()
            for key in dotted_keys(inner, f"{prefix}.{name}" if prefix else name)
        ]
    if isinstance(value, list):
        return [prefix] + [
            key for i, v in enumerate(value) for key in dotted_keys(v, f"{prefix}[{i}]")
        ]
    return [prefix]


#: Every dotted key of the shipped scenarios, with the index of each array element.
KEYS = sorted({key for tables in SHIPPED.values() for key in dotted_keys(tables)})
#: Free-space settings of the fuzzed dry runs: a short search, so that a blocked move fails fast.
FAST = FreeSpaceOptions(budget_s=0.2, retries=0, recheck_step_m=0.005)

keys = st.one_of(
    st.sampled_from(["name", "seed", "port", "motion", "path", "kind", "roll", "p1", "x"]),
    st.text(min_size=0, max_size=8),
)
scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(2**80), max_value=2**80),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-320, 1e308, -1e308, 2.0**63, 0.3, 1e12, 1e-12]),
    st.text(max_size=12),
    st.sampled_from(["F2", "custom", "line", "circle", "linear", "piecewise", "optimal"]),
    st.datetimes(min_value=datetime(1, 1, 1), max_value=datetime(9999, 12, 31)),
    st.dates(min_value=date(1, 1, 1)),
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
    max_leaves=12,
)


def toml_value(value: Any) -> str:
    """``value`` as TOML text (tables inline)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, datetime | date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    items = (f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items())
    return "{" + ", ".join(items) + "}"


def toml_document(tables: dict[str, Any]) -> str:
    """A TOML document of the top-level keys of ``tables``."""
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in tables.items())


def check(text: str) -> Scenario | None:
    """Load ``text``: the scenario, or None after checking the one error it raised."""
    refused: ScenarioError | None = None
    try:
        scenario = scenario_from_text(text, name="fuzz")
    except ScenarioError as error:
        refused = error
    if refused is not None:
        message = str(refused)
        if not message.startswith("invalid TOML"):
            named = repr(refused.key) in message or (refused.key and refused.key in message)
            assert named, (refused.key, message)
        return None
    assert load_scenario(scenario.to_toml()) == scenario
    return scenario


def _parts(key: str) -> list[str | int]:
    out: list[str | int] = []
    for part in key.split("."):
        name, *indices = part.replace("]", "").split("[")
        out.append(name)
        out += [int(i) for i in indices]
    return out


def mutated(tables: dict[str, Any], key: str, action: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``tables`` with ``key`` replaced by ``value``, deleted, or given a sibling."""
    copy: dict[str, Any] = json.loads(json.dumps(tables))
    *head, last = _parts(key)
    parent: Any = copy
    for part in head:
        parent = parent[part]
    if action == "replace":
        parent[last] = value
    elif action == "delete":
        del parent[last]
    elif isinstance(parent, dict):
        parent[f"{last}_unknown"] = value
    return copy


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200))
def test_random_text_is_accepted_or_refused_with_one_message(text: str) -> None:
    check(text)


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(["name", "seed", "port", "motion", "x"]) | keys, values))
def test_random_documents_are_accepted_or_refused_with_one_message(tables: dict[str, Any]) -> None:
    check(toml_document(tables))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(sorted(SHIPPED)).flatmap(
        lambda name: st.tuples(st.just(name), st.sampled_from(dotted_keys(SHIPPED[name])))
    ),
    st.sampled_from(["replace", "replace", "delete", "add"]),
    values,
)
def test_a_shipped_scenario_with_one_bad_key_is_accepted_or_refused_naming_a_key(
    where: tuple[str, str], action: str, value: Any
) -> None:
    name, key = where
    check(toml_document(mutated(SHIPPED[name], key, action, value)))


def lookup(tables: dict[str, Any], key: str) -> Any:
    """The value at a dotted key (None where there is none)."""
    value: Any = tables
    for part in _parts(key):
        if not isinstance(value, dict | list):
            return None
        try:
            value = value[part]  # type: ignore[index]
        except (KeyError, IndexError, TypeError):
            return None
    return value


#: The numeric keys of rp3b.
NUMBERS = [
    k
    for k in KEYS
    if isinstance(lookup(SHIPPED["rp3b"], k), int | float)
    and not isinstance(lookup(SHIPPED["rp3b"], k), bool)
]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(NUMBERS),
    st.sampled_from([0.0, 1e-300, 1e-3, 0.5, 0.9, 1.1, 2.0, -1.0, 10.0, 1e3, 1e300]),
)
def test_a_varied_scenario_that_loads_is_dry_run_to_a_result(key: str, factor: float) -> None:
    tables = SHIPPED["rp3b"]
    value = lookup(tables, key)
    scaled = type(value)(value * factor) if value else factor
    scenario = check(toml_document(mutated(tables, key, "replace", scaled)))
    if scenario is None:
        return
    result = dry_run(scenario, free_space=FAST)
    assert isinstance(result, DryRunResult)
    assert [row["name"] for row in result.rows] == list(ROWS)
    assert result.success == (result.failure_phase is None)
    assert result.success or result.reason


SENSIBLE_BOUNDS = [
    ("[wall]\nstiffness = 1e12", "wall.stiffness", "at most 100000 [N/m] (a stiffer wall"),
    ("[motion]\ntip_speed = 1e-9", "motion.tip_speed", "at least 0.001 [m/s]"),
    ("[motion]\ntip_acceleration = 1e-9", "motion.tip_acceleration", "at least 0.001 [m/s^2]"),
    ("[motion]\ninsertion_speed = 1e-9", "motion.insertion_speed", "at least 0.001 [m/s]"),
    ("[motion]\njoint_speed_factor = 1e-9", "motion.joint_speed_factor", "at least 0.01 ("),
    ("[motion]\njoint_acceleration = 1e-9", "motion.joint_acceleration", "at least 0.01 [rad/s^2]"),
    ("[planner]\nsmoothness = 1e308", "planner.smoothness", "at most 1000 [1/rad]"),
    ("[instrument]\nmax_insertion = 1e-300", "instrument.max_insertion", "at least 0.01 [m]"),
    ("[path.roll]\nroll = 1e300", "path.roll.roll", "at most 6.28319 [rad]"),
    ('[path.roll]\nkind = "linear"\nroll0 = -7\nroll1 = 0', "path.roll.roll0", "at least -6.28"),
    (
        '[path.roll]\nkind = "piecewise"\ns_knots = [0, 1]\nrolls = [0, 9]',
        "path.roll.rolls[1]",
        "at most 6.28319 [rad]",
    ),
    ('[port]\nname = "custom"\nposition = [0, 1e300, 0]', "port.position[1]", "at most 10 [m]"),
    (
        "[path]\np1 = [0, 0, -0.1]\np2 = [0, 1e-300, -0.1]",
        "path",
        "tip paths of at least 0.0001 m",
    ),
    (
        '[motion]\ntip_speed = 0.001\n[path]\nkind = "helix"\ncenter = [0, 0, -0.1]\n'
        "radius = 0.05\npitch = 0\nturns = 20",
        "motion.tip_speed",
        "allowed are pivots of at most 3600 s",
    ),
]


@pytest.mark.parametrize(
    ("text", "key", "fragment"), SENSIBLE_BOUNDS, ids=[b[1] for b in SENSIBLE_BOUNDS]
)
def test_a_value_past_its_sensible_bound_is_refused_with_the_key_and_why(
    text: str, key: str, fragment: str
) -> None:
    with pytest.raises(ScenarioError) as caught:
        scenario_from_text(text + "\n", name="t")
    assert caught.value.key == key
    assert key in str(caught.value)
    assert fragment in str(caught.value)


@pytest.mark.parametrize(
    "quaternion", [[1e308, 1e308, 0.0, 0.0], [5e-324, 0.0, 0.0, 0.0]], ids=["huge", "tiny"]
)
def test_a_huge_or_tiny_port_quaternion_is_a_rotation(quaternion: list[float]) -> None:
    text = f'[port]\nname = "custom"\nposition = [0.5, 0, 0.3]\nquaternion_wxyz = {quaternion}\n'
    R = scenario_from_text(text, name="t").port.X_WF[:3, :3]
    assert abs(float(R[0, 0]) - 1.0) < 1e-12
