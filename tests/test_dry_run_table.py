"""The dry run picks the scenario's ``[pick] instrument`` where ``[table]`` puts it."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.kinematics import fk
from trocar.robots import bh282, instrument, scene
from trocar.scenario import scenario_from_text
from trocar.task.dry_run import dry_run

PLACED = """name = "placed"
[pick]
instrument = "instrument_3"
[[table.instruments]]
name = "instrument_3"
xy = [-0.25, -0.47]
yaw_deg = 15.0
"""


def test_the_dry_run_grasps_the_named_instrument_at_its_table_place() -> None:
    scenario = scenario_from_text(PLACED)
    result = dry_run(scenario)
    assert result.success, result.reason
    pick = result.facts["pick"]
    assert pick["instrument"] == "instrument_3"
    X_WI = np.asarray(pick["X_WI"])
    default = np.asarray(scene.X_WI[scene.INSTRUMENT_NAMES.index("instrument_3")])
    # The pose is the [[table.instruments]] entry's: its origin at xy, turned 15 deg about z.
    np.testing.assert_allclose(X_WI[:2, 3], [-0.25, -0.47], atol=1e-12)
    assert X_WI[2, 3] == default[2, 3]
    cos = (np.trace(default[:3, :3].T @ X_WI[:3, :3]) - 1.0) / 2.0
    assert np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))) == pytest.approx(15.0, abs=1e-6)
    # The planned grasp puts the palm over that instrument's handle (on its axis seen from
    # above, between the handle's ends), not over the default place.
    X_WH = np.asarray(scene.X_WB) @ fk(np.asarray(pick["q_grasp"])) @ np.asarray(bh282.X_EH)

    def in_body(X: np.ndarray) -> np.ndarray:
        return np.asarray(X[:3, :3].T @ (X_WH[:3, 3] - X[:3, 3]))

    p_I = in_body(X_WI)
    assert abs(p_I[0]) < 2e-3
    assert -float(instrument.HANDLE_SIZE[2]) < p_I[2] < 0.0
    q_I = in_body(default)
    assert abs(q_I[0]) > 0.02 or not -float(instrument.HANDLE_SIZE[2]) < q_I[2] < 0.0
    # The tool-in-hand transform holds the named instrument where it lies.
    X_EI = np.asarray(result.facts["X_EI"])
    X_WE = np.asarray(scene.X_WB) @ fk(np.asarray(pick["q_grasp"]))
    np.testing.assert_allclose(X_WE @ X_EI, X_WI, atol=1e-9)


def test_without_table_keys_the_dry_run_picks_the_default_instrument_at_its_scene_pose() -> None:
    result = dry_run(scenario_from_text('name = "plain"\n'))
    assert result.success, result.reason
    pick = result.facts["pick"]
    assert pick["instrument"] == "instrument_1"
    np.testing.assert_array_equal(np.asarray(pick["X_WI"]), np.asarray(scene.X_WI[0]))
