"""The [pick], [table], [camera] and [port] source keys: defaults, round trips and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.robots import scene
from trocar.scenario import ScenarioError, load_scenario, scenario_from_text
from trocar.scenario.table import TableSpec, instrument_poses, placement_problem


def test_defaults_keep_the_scene_layout_and_the_known_port() -> None:
    spec = scenario_from_text("")
    assert spec.pick.instrument == "instrument_1"
    assert spec.port.source == "known"
    assert (spec.camera.width, spec.camera.height, spec.camera.light_scale) == (1280, 720, 1.0)
    poses = instrument_poses(spec.table, spec.seed)
    for k, name in enumerate(scene.INSTRUMENT_NAMES):
        np.testing.assert_allclose(poses[name], scene.X_WI[k], atol=1e-15)


def test_placements_jitter_and_camera_round_trip_through_toml() -> None:
    text = """
[pick]
instrument = "instrument_3"
[port]
name = "F2"
source = "vision"
[table]
jitter_xy = 0.02
jitter_yaw_deg = 10.0
[[table.instruments]]
name = "instrument_3"
xy = [-0.25, -0.60]
yaw_deg = 15.0
[camera]
light_scale = 0.7
width = 640
height = 360
"""
    spec = scenario_from_text(text)
    assert spec.pick.instrument == "instrument_3"
    assert spec.port.source == "vision"
    assert spec.table.instruments[0].yaw_deg == 15.0
    again = load_scenario(spec.to_toml())
    assert again == spec
    assert again.table.instruments[0].xy.tolist() == [-0.25, -0.60]


def test_placement_and_yaw_set_the_pose_and_the_jitter_is_seeded() -> None:
    # Turned to lie across the table beyond the other instruments' tips.
    table = scenario_from_text(
        '[[table.instruments]]\nname = "instrument_2"\nxy = [-0.3, -1.01]\nyaw_deg = 90.0\n'
    ).table
    X = instrument_poses(table, 0)["instrument_2"]
    np.testing.assert_allclose(X[:2, 3], [-0.3, -1.01])
    # Turned 90 deg about world z from the shaft along -y: the shaft now points along +x.
    np.testing.assert_allclose(X[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    jittered = TableSpec(jitter_xy=0.03, jitter_yaw_deg=25.0)
    a, b = instrument_poses(jittered, 5), instrument_poses(jittered, 5)
    c = instrument_poses(jittered, 6)
    assert all(np.array_equal(a[n], b[n]) for n in a)
    assert not all(np.array_equal(a[n], c[n]) for n in a)
    offsets = [a[n][:2, 3] - scene.X_WI[k, :2, 3] for k, n in enumerate(scene.INSTRUMENT_NAMES)]
    assert np.max(np.abs(offsets)) <= 0.03
    problem = placement_problem(
        {n: (a[n][:2, 3], float(np.arctan2(a[n][1, 0], a[n][0, 0]))) for n in a}
    )
    assert problem == ""


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ('[pick]\ninstrument = "scalpel"', "pick.instrument", "instrument_1"),
        (
            '[[table.instruments]]\nname = "forceps"\nxy = [0.0, -0.5]',
            "table.instruments.name",
            "instrument_4",
        ),
        (
            '[[table.instruments]]\nname = "instrument_1"\nxy = [1.5, -0.5]',
            "table.instruments",
            "off the table",
        ),
        (
            '[[table.instruments]]\nname = "instrument_1"\nxy = [-0.42, -0.53]',
            "table.instruments",
            "overlap",
        ),
        ('[[table.instruments]]\nname = "instrument_1"', "table.instruments.xy", "required"),
        (
            '[[table.instruments]]\nname = "instrument_1"\nxy = [-0.6, -0.53]\nroll = 1',
            "table.instruments.roll",
            "allowed keys",
        ),
        ("[table]\njitter_xy = 0.5", "table.jitter_xy", "0.1"),
        ("[table]\njitter_yaw_deg = -1.0", "table.jitter_yaw_deg", "90"),
        ("[table]\nspacing = 1.0", "table.spacing", "allowed keys"),
        ("[camera]\nlight_scale = 0.0", "camera.light_scale", "0.2"),
        ("[camera]\nwidth = 12", "camera.width", "64"),
        ("[camera]\nheight = 720.0", "camera.height", "integer"),
        ('[port]\nsource = "lidar"', "port.source", "vision"),
    ],
)
def test_bad_keys_give_one_error_naming_the_key(text: str, key: str, words: str) -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_text(text)
    assert info.value.key == key
    assert key in str(info.value)
    assert words in str(info.value)


def test_two_entries_for_one_instrument_are_refused() -> None:
    text = (
        '[[table.instruments]]\nname = "instrument_1"\nxy = [-0.6, -0.53]\n'
        '[[table.instruments]]\nname = "instrument_1"\nxy = [-0.7, -0.53]\n'
    )
    with pytest.raises(ScenarioError, match="placed twice") as info:
        scenario_from_text(text)
    assert info.value.key == "table.instruments"


def test_a_jitter_that_cannot_keep_them_apart_is_refused() -> None:
    # Four instruments side by side 0.11 m apart cannot all turn 90 deg and stay apart.
    entries = "".join(
        f'[[table.instruments]]\nname = "instrument_{k}"\nxy = [{x:.2f}, -0.6]\n'
        for k, x in zip(range(1, 5), [-0.6, -0.49, -0.38, -0.27], strict=True)
    )
    spec = scenario_from_text(entries + "[table]\njitter_yaw_deg = 90.0\n")
    with pytest.raises(ScenarioError, match="no seeded draw") as info:
        instrument_poses(spec.table, 0)
    assert info.value.key == "table.jitter_xy"
