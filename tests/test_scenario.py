"""Scenario files: validation messages, defaults, exact TOML round trips, shipped scenarios."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trocar.errors import TrocarError
from trocar.geometry import make_pose, rot_x
from trocar.rcm.frames import tool_in_flange
from trocar.rcm.motion import ToolMotion
from trocar.rcm.paths import Line, RollProfile, rp3b_line
from trocar.rcm.pivot import PivotOptions, PortSetup, solve_motion
from trocar.robots import iiwa14, scene
from trocar.scenario import (
    TOP_LEVEL_KEYS,
    MotionSpec,
    PlannerSpec,
    PortSpec,
    Scenario,
    ScenarioError,
    dumps,
    load_scenario,
    parse_scenario,
    scenario_from_text,
)

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = sorted(SCENARIO_DIR.glob("*.toml"))
X_WB = make_pose(np.eye(3), [0.0, 0.0, 1.0])


def error_of(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        scenario_from_text(text, name="t")
    return caught.value


def test_the_expected_scenarios_are_shipped() -> None:
    names = {path.stem for path in SHIPPED}
    expected = {"rp3b", "circle", "helix", "spline"} | {f"port_F{k}" for k in range(1, 5)}
    assert expected <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_loads_and_round_trips_exactly(path: Path) -> None:
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    assert path.read_text().startswith("#"), "every shipped file starts with a comment header"
    text = scenario.to_toml()
    again = load_scenario(text)
    assert again == scenario
    assert tomllib.loads(text) == scenario.to_dict()
    assert again.to_toml() == text
    assert np.array_equal(again.port.X_WF, scenario.port.X_WF)
    assert again.path.describe() == scenario.path.describe()


def test_an_empty_file_gives_every_default() -> None:
    scenario = scenario_from_text("", name="defaults")
    assert scenario == Scenario("defaults")
    assert (scenario.name, scenario.description, scenario.seed) == ("defaults", "", 0)
    assert scenario.port.name == "F2"
    assert np.array_equal(scenario.port.X_WF, scene.X_WF[1])
    assert scenario.instrument.tip_in_flange.tolist() == [-0.49, 0.0, 0.095]
    assert scenario.instrument.shaft_in_flange.tolist() == [-1.0, 0.0, 0.0]
    assert scenario.instrument.max_insertion == 0.30
    assert scenario.path.describe() == rp3b_line().describe()
    assert scenario.roll == RollProfile.constant(0.0)
    motion = scenario.motion
    assert (motion.tip_speed, motion.tip_acceleration, motion.insertion_speed) == (0.02, 0.05, 0.02)
    assert (motion.joint_speed_factor, motion.joint_acceleration) == (0.5, 1.0)
    assert (motion.approach_height, motion.dwell) == (0.05, 1.0)
    assert motion.start_q.tolist() == [0.0, -0.35, 0.0, 1.2, 0.0, -1.0, 0.0]
    assert scenario.wall.stiffness == 500.0
    assert scenario.planner == PlannerSpec(60, 0.001, "optimal", 1e-9, 1.0, True)
    resolved = tomllib.loads(scenario.to_toml())
    assert list(resolved) == list(TOP_LEVEL_KEYS)
    assert set(resolved["motion"]) == {a.name for a in dataclasses.fields(MotionSpec)}
    assert resolved["path"]["roll"] == {"kind": "constant", "roll": 0.0}


def test_the_name_defaults_to_the_file_stem(tmp_path: Path) -> None:
    file = tmp_path / "my_case.toml"
    file.write_text('[port]\nname = "F4"\n')
    scenario = load_scenario(file)
    assert scenario.name == "my_case"
    assert scenario.port.name == "F4"
    bad = tmp_path / "has space.toml"
    bad.write_text("")
    with pytest.raises(ScenarioError, match="the file has no name key"):
        load_scenario(bad)


@pytest.mark.parametrize("index", range(4))
def test_named_ports_have_exactly_the_scene_poses(index: int) -> None:
    name = scene.PORT_NAMES[index]
    scenario = scenario_from_text(f'[port]\nname = "{name}"\n', name="t")
    assert np.array_equal(scenario.port.X_WF, scene.X_WF[index])


def test_custom_ports_from_a_rotation_or_a_quaternion_round_trip() -> None:
    angle, p = -0.3, [0.5, 0.05, 1.4]
    by_angle = scenario_from_text(
        f'[port]\nname = "custom"\nposition = {p}\nrotation_x = {angle}\n', name="t"
    )
    assert np.array_equal(by_angle.port.X_WF, make_pose(rot_x(angle), p))
    q = [math.cos(angle / 2) * 2, math.sin(angle / 2) * 2, 0, 0]  # not unit: normalised
    by_quaternion = scenario_from_text(
        f'[port]\nname = "custom"\nposition = {p}\nquaternion_wxyz = {q}\n', name="t"
    )
    np.testing.assert_allclose(by_quaternion.port.X_WF, by_angle.port.X_WF, atol=1e-15)
    for scenario in (by_angle, by_quaternion):
        assert load_scenario(scenario.to_toml()) == scenario
    assert by_quaternion.port.to_dict()["quaternion_wxyz"] == [float(v) for v in q]
    upright = PortSpec.custom([0.5, 0.0, 1.4])
    assert np.array_equal(upright.X_WF[:3, :3], np.eye(3))
    direct = PortSpec("custom", make_pose(rot_x(0.2), p)).to_dict()
    np.testing.assert_allclose(direct["quaternion_wxyz"], [math.cos(0.1), math.sin(0.1), 0, 0])
    with pytest.raises(ScenarioError, match="must be the scene's pose"):
        PortSpec("F1", scene.X_WF[1])


def test_the_instrument_pose_and_planner_options_follow_the_specs() -> None:
    text = "[instrument]\ntip_in_flange = [-0.4, 0.01, 0.1]\nshaft_in_flange = [-2, 0, 0.1]\n"
    text += '[planner]\npsi_samples = 36\npsi_mode = "constant"\nlimit_margin_deg = 2.0\n'
    scenario = scenario_from_text(text, name="t")
    expected = tool_in_flange([-0.4, 0.01, 0.1], [-2.0, 0.0, 0.1])
    assert np.array_equal(scenario.instrument.X_ET, expected)
    options = scenario.planner.options()
    assert isinstance(options, PivotOptions)
    assert (options.psi_samples, options.psi_mode, options.elbow_up) == (36, "constant", True)
    assert options.limit_margin == pytest.approx(np.deg2rad(2.0), rel=1e-15)
    assert (options.tolerance_m, options.smoothness) == (1e-9, 0.001)


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ('kind = "constant"\nroll = 0.25', RollProfile.constant(0.25)),
        ('kind = "linear"\nroll0 = -0.1\nroll1 = 0.4', RollProfile.linear(-0.1, 0.4)),
        (
            'kind = "piecewise"\ns_knots = [0, 0.5, 1]\nrolls = [0, 0.2, 0]',
            RollProfile.piecewise([0.0, 0.5, 1.0], [0.0, 0.2, 0.0]),
        ),
        ('kind = "piecewise"\ns_knots = [0, 1]\nrolls = [1, 1]', RollProfile.constant(1.0)),
    ],
)
def test_roll_profiles_are_read_and_written_back(table: str, expected: RollProfile) -> None:
    scenario = scenario_from_text(f"[path.roll]\n{table}\n", name="t")
    assert scenario.roll == expected
    assert load_scenario(scenario.to_toml()).roll == expected


def test_scenarios_compare_by_value_and_replace_revalidates() -> None:
    base = Scenario("a")
    assert dataclasses.replace(base, seed=7) != base
    assert dataclasses.replace(base, seed=7) == Scenario("a", seed=7)
    assert Scenario("a", path=Line([0, 0, -0.1], [0, 0.1, -0.1])) == base
    with pytest.raises(ScenarioError, match="seed must be an integer in"):
        dataclasses.replace(base, seed=-1)


def test_an_unknown_top_level_key_lists_the_allowed_ones() -> None:
    error = error_of('name = "x"\ncolour = "blue"\n')
    assert error.key == "colour"
    assert "unknown key 'colour'" in str(error)
    assert "allowed keys of the top level: " + ", ".join(TOP_LEVEL_KEYS) in str(error)


def test_an_unknown_key_in_a_table_names_its_dotted_path_and_lists_the_table() -> None:
    error = error_of("[motion]\ntip_sped = 0.01\n")
    assert error.key == "motion.tip_sped"
    message = str(error)
    assert "unknown key 'motion.tip_sped'" in message
    fields = ", ".join(a.name for a in dataclasses.fields(MotionSpec))
    assert f"allowed keys of [motion]: {fields}" in message
    error = error_of('[path]\nkind = "line"\np1 = [0, 0, -0.1]\np2 = [0, 0, -0.2]\nradius = 1\n')
    assert "unknown key 'path.radius'" in str(error)
    assert "allowed keys of [path] for kind 'line': kind, p1, p2, roll" in str(error)
    error = error_of('[path.roll]\nkind = "linear"\nroll0 = 0\nroll1 = 1\nroll = 2\n')
    assert "allowed keys of [path.roll] for kind 'linear': kind, roll0, roll1" in str(error)


BAD_VALUES = [
    ("[motion]\ntip_speed = -0.01", "motion.tip_speed", ["(0, 0.2] [m/s]", "got -0.01"]),
    ('[motion]\ntip_speed = "fast"', "motion.tip_speed", ["finite number", "'fast' (str)"]),
    ("[motion]\ndwell = 61", "motion.dwell", ["[0, 60] [s]", "got 61.0"]),
    (
        "[motion]\njoint_speed_factor = 0",
        "motion.joint_speed_factor",
        ["number in (0, 1], got 0.0"],
    ),
    (
        "[motion]\nstart_q = [0, 2.5, 0, -1.2, 0, 1, 0]",
        "motion.start_q[1]",
        ["(joint 2)", "iiwa14 joint limits [-2.094395, 2.094395] rad", "got 2.5"],
    ),
    (
        "[motion]\nstart_q = [0, 0.35, 0, -1.2, 0, 1]",
        "motion.start_q",
        ["an array of 7 finite numbers [rad]", "got 6 elements"],
    ),
    ('[port]\nname = "F5"', "port.name", ["'F1', 'F2', 'F3', 'F4', 'custom'", "'F5'"]),
    ('[port]\nname = "custom"', "port.position", ["required for port.name = 'custom'"]),
    (
        '[port]\nname = "F2"\nposition = [0, 0, 1]',
        "port.position",
        ["only allowed with port.name = 'custom'"],
    ),
    (
        '[port]\nname = "custom"\nposition = [0, 0]',
        "port.position",
        ["an array of 3 finite numbers [m]", "got 2 elements"],
    ),
    (
        '[port]\nname = "custom"\nposition = [0, 0, 1]\nrotation_x = 0.1\n'
        "quaternion_wxyz = [1, 0, 0, 0]",
        "port.quaternion_wxyz",
        ["exclusive"],
    ),
    (
        '[port]\nname = "custom"\nposition = [0, 0, 1]\nquaternion_wxyz = [0, 0, 0, 0]',
        "port.quaternion_wxyz",
        ["nonzero quaternion"],
    ),
    ('port = "F2"', "port", ["port must be a table", "'F2' (str)"]),
    ("[instrument]\nmax_insertion = 0.5", "instrument.max_insertion", ["(0, 0.415] [m]"]),
    ("[instrument]\nshaft_in_flange = [0, 0, 0]", "instrument.shaft_in_flange", ["nonzero"]),
    ("[wall]\nstiffness = -1", "wall.stiffness", ["a finite number >= 0 [N/m]", "got -1.0"]),
    ("[planner]\npsi_samples = 72.0", "planner.psi_samples", ["integer in [12, 720]", "float"]),
    ("[planner]\npsi_samples = 8", "planner.psi_samples", ["integer in [12, 720]", "got 8"]),
    ('[planner]\npsi_mode = "best"', "planner.psi_mode", ["'optimal', 'constant'", "'best'"]),
    ("[planner]\ntolerance = 1e-3", "planner.tolerance", ["[1e-12, 1e-06] [m]"]),
    ("[planner]\nelbow_up = 1", "planner.elbow_up", ["true or false", "1 (int)"]),
    ("seed = -1", "seed", ["an integer in [0, 9223372036854775807]", "got -1"]),
    ("seed = 1.5", "seed", ["an integer", "1.5 (float)"]),
    ('name = "a b"', "name", ["letters, digits", "'a b'"]),
    ("description = 3", "description", ["must be a string", "3 (int)"]),
    ('[path]\nkind = "spiral"', "path.kind", ["'arc', 'bezier', 'bspline'", "'spiral'"]),
    ('[path]\nkind = "circle"\ncenter = [0, 0, -0.1]', "path.radius", ["required", "circle"]),
    (
        '[path]\nkind = "circle"\ncenter = [0, 0, -0.1]\nradius = -0.02',
        "path.radius",
        ["path.radius must be positive [m]", "-0.02"],
    ),
    (
        '[path]\nkind = "circle"\ncenter = [0, 0, -0.1]\nradius = "big"',
        "path.radius",
        ["path.radius must be a real number", "'big'"],
    ),
    ("[path]\np1 = [0, -0.1]\np2 = [0, 0.1, -0.1]", "path.p1", ["path.p1 must", "(2,)"]),
    (
        "[path]\np1 = [0, 0, -0.1]\np2 = [0, 0.1, 0.01]",
        "path",
        ["path: line path leaves the body at s = 0.", "the tip must stay below it"],
    ),
    (
        "[path]\np1 = [0, 0, -0.1]\np2 = [0, 0, -0.35]",
        "path",
        ["needs more insertion", "max_insertion = 300.000 mm", "s = 0.8"],
    ),
    (
        '[path]\nkind = "circle"\ncenter = [0, 0, -0.1]\nradius = 1e300',
        "path",
        ["path: the circle path is 6.28319e+300 m long; allowed are tip paths up to 100 m"],
    ),
    (
        '[rcm_loop]\nerror_source = "camera"',
        "rcm_loop.error_source",
        ["'tracker'", "'kinematics'", "'adaptive'"],
    ),
    ("[rcm_loop]\ntool_noise_floor_m = -1e-6", "rcm_loop.tool_noise_floor_m", ["m"]),
    ("[rcm_loop]\ntool_noise_floor_rad = 0.5", "rcm_loop.tool_noise_floor_rad", ["rad"]),
    ("[rcm_loop]\ntool_creep_m_s = -1e-6", "rcm_loop.tool_creep_m_s", ["m/s"]),
    ("[rcm_loop]\ntool_creep_rad_s = 0.5", "rcm_loop.tool_creep_rad_s", ["rad/s"]),
    (
        '[rcm_loop]\ntool_filter = "kalman"',
        "rcm_loop.tool_filter",
        ["'alpha_beta'", "'first_order'"],
    ),
    ('[path.roll]\nkind = "twist"', "path.roll.kind", ["'constant', 'linear', 'piecewise'"]),
    ('[path.roll]\nkind = "linear"\nroll0 = 0', "path.roll.roll1", ["required"]),
    (
        '[path.roll]\nkind = "piecewise"\ns_knots = [0, 0.7, 0.5, 1]\nrolls = [0, 0, 0, 0]',
        "path.roll",
        ["path.roll: s_knots must increase strictly from 0.0 to 1.0"],
    ),
]


@pytest.mark.parametrize(("text", "key", "fragments"), BAD_VALUES, ids=[b[1] for b in BAD_VALUES])
def test_a_bad_value_names_its_dotted_key_and_what_is_allowed(
    text: str, key: str, fragments: list[str]
) -> None:
    error = error_of(text + "\n")
    assert isinstance(error, TrocarError)
    assert isinstance(error, ValueError)
    assert error.key == key
    message = str(error)
    assert message.startswith(key) or message.startswith("unknown") or key in message
    for fragment in fragments:
        assert fragment in message, message


def test_a_missing_file_and_a_syntax_error_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"scenario file '.*nowhere\.toml' not found"):
        load_scenario(tmp_path / "nowhere.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "x"\n\n[motion\ntip_speed = 0.01\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(broken)
    message = str(caught.value)
    assert str(broken) in message
    assert "invalid TOML" in message
    assert "line 3, column" in message


def test_a_bad_value_in_a_file_names_the_file_and_the_key(tmp_path: Path) -> None:
    file = tmp_path / "fast.toml"
    file.write_text("[motion]\ntip_speed = 5.0\n")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(str(file))
    assert str(caught.value).startswith(f"{file}: motion.tip_speed must be")
    assert caught.value.key == "motion.tip_speed"


def test_parse_scenario_takes_tables_from_python() -> None:
    data: dict[str, Any] = {"seed": 3, "motion": {"start_q": np.zeros(7), "dwell": 2}}
    scenario = parse_scenario(data, name="py")
    assert scenario.seed == 3
    assert scenario.motion.dwell == 2.0
    assert isinstance(scenario.motion.dwell, float)
    assert not scenario.motion.start_q.flags.writeable


TOML_SCALARS = (
    st.booleans()
    | st.integers(min_value=-(2**63), max_value=2**63 - 1)
    | st.floats(allow_nan=False)
    | st.text()
)
TOML_ARRAYS = st.lists(st.floats(allow_nan=False), max_size=4) | st.lists(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3), max_size=3
)
TOML_TABLES = st.recursive(
    st.dictionaries(st.text(max_size=8), TOML_SCALARS | TOML_ARRAYS, max_size=4),
    lambda inner: st.dictionaries(
        st.text(max_size=8), TOML_SCALARS | TOML_ARRAYS | inner, max_size=4
    ),
    max_leaves=12,
)


@settings(max_examples=200, deadline=None)
@given(TOML_TABLES)
def test_the_toml_writer_round_trips_through_tomllib_exactly(data: dict[str, Any]) -> None:
    assert tomllib.loads(dumps(data)) == data


def test_the_toml_writer_refuses_what_toml_cannot_hold() -> None:
    with pytest.raises(ScenarioError, match=r"cannot write a\.b = None"):
        dumps({"a": {"b": None}})
    assert dumps({"x": np.float64(0.1), "v": np.arange(2.0)}) == "x = 0.1\nv = [0.0, 1.0]\n"


ANY_VALUE = (
    TOML_SCALARS | TOML_ARRAYS | st.dictionaries(st.sampled_from(["kind", "roll"]), TOML_SCALARS)
)


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(SHIPPED),
    st.sampled_from([*TOP_LEVEL_KEYS, "port", "path", "path", "motion", "planner"]),
    st.text(max_size=12) | st.sampled_from(["kind", "radius", "p1", "roll", "position", "name"]),
    ANY_VALUE,
)
def test_any_value_at_any_key_gives_a_scenario_or_one_scenario_error(
    file: Path, table: str, key: str, value: object
) -> None:
    data = tomllib.loads(file.read_text())
    if isinstance(data.get(table), dict):
        data[table][key] = value
    else:
        data[table] = value
    try:
        outcome = parse_scenario(data, name="fuzz").name
    except ScenarioError as error:
        outcome = str(error)
    assert outcome


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_is_solvable_forward_backward_and_on_approach(path: Path) -> None:
    scenario = load_scenario(path)
    setup = PortSetup(X_WF=scenario.port.X_WF, X_WB=X_WB, X_ET=scenario.instrument.X_ET)
    options = scenario.planner.options()
    forward = ToolMotion(scenario.path, roll=scenario.roll)
    backward = ToolMotion(scenario.path.reversed(), roll=scenario.roll.reversed())
    depth = -float(scenario.path.position(0.0)[2])
    approach = ToolMotion.axial_line(-scenario.motion.approach_height, depth)
    for motion in (forward, backward, approach):
        solution = solve_motion(motion, setup, options)
        assert solution.success, solution.reason
        assert solution.rcm_check_max_m <= scenario.planner.tolerance
        assert solution.path is not None
        q = solution.path.q
        assert np.all(q >= iiwa14.Q_MIN)
        assert np.all(q <= iiwa14.Q_MAX)
