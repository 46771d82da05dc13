"""The dry run plans every phase of the physics task without a physics world."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest

from trocar.scenario import (
    MotionSpec,
    Scenario,
    load_scenario,
    resolve_scenario,
    scenario_from_text,
)
from trocar.sim.world import World
from trocar.task.dry_run import ROWS, DryRunResult, dry_run
from trocar.task.physics import physics_phases

UNREACHABLE = {
    "custom port far away": '[port]\nname = "custom"\nposition = [5, 5, 5]\nrotation_x = 0\n',
    "custom port behind the robot": '[port]\nname = "custom"\nposition = [-0.6, 0, 0.4]\n',
    "approach at its highest": "[motion]\napproach_height = 0.3\n",
}


def _no_world(*args: Any, **kwargs: Any) -> None:
    raise AssertionError("the dry run built a physics World")


@pytest.fixture(scope="module")
def rp3b() -> Iterator[DryRunResult]:
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(World, "__init__", _no_world)
        yield dry_run(load_scenario(resolve_scenario("rp3b")))


def test_the_rows_are_those_of_a_physics_run_summary_in_order() -> None:
    assert tuple(row for phase in physics_phases() for row in phase.rows) == ROWS


def test_rp3b_plans_every_phase_without_building_a_world(rp3b: DryRunResult) -> None:
    assert rp3b.success, rp3b.reason
    assert rp3b.reason == ""
    assert rp3b.failure_phase is None
    assert [row["name"] for row in rp3b.rows] == list(ROWS)
    assert all(row["status"] == "success" and row["reason"] == "" for row in rp3b.rows)


def test_rp3b_rows_have_planned_durations_where_the_arm_moves(rp3b: DryRunResult) -> None:
    start, *moving = rp3b.rows
    assert start["duration_s"] == 0.0, "the start at home is a reset, not a move"
    for row in moving:
        if row["name"] == "approach":
            # The transport ends at the approach start: with the nominal grasp the re-planned
            # approach is a move of length 0.
            assert row["duration_s"] == pytest.approx(0.0, abs=1e-9)
        else:
            assert row["duration_s"] > 0.0, row["name"]
    assert rp3b.duration_s == pytest.approx(sum(r["duration_s"] for r in rp3b.rows), rel=1e-12)
    assert rp3b.planning_time_s == pytest.approx(
        sum(r["planning_time_s"] for r in rp3b.rows), rel=1e-12
    )
    stills = [r["duration_s"] for r in rp3b.rows if r["name"] == "still"]
    assert stills == pytest.approx([1.0, 1.0], abs=1e-12), "rp3b's motion.dwell is 1 s"


def test_rp3b_reports_the_roll_the_pivot_and_the_reachability(rp3b: DryRunResult) -> None:
    facts = rp3b.facts
    assert facts["tip_roll_rad"] == 0.0
    assert facts["planner"]["gc"][1] == 1.0, "the pivot keeps the elbow side of the start"
    assert facts["grasp"]["success"]
    assert facts["place"]["success"]
    assert set(facts["free_space"]) == {"pick", "transport", "place", "home"}
    assert all(move["success"] for move in facts["free_space"].values())
    assert min(facts["manipulability"].values()) > 5e-3


def test_a_dry_run_result_is_frozen_and_json_ready(rp3b: DryRunResult) -> None:
    with pytest.raises(TypeError):
        rp3b.rows[0]["status"] = "failed"  # type: ignore[index]
    text = json.dumps(rp3b.to_dict())
    assert json.loads(text)["rows"][5]["name"] == "pivot"


@pytest.mark.parametrize("text", UNREACHABLE.values(), ids=UNREACHABLE.keys())
def test_an_unreachable_port_fails_in_the_transport_with_the_planners_reason(text: str) -> None:
    scenario = scenario_from_text(text, name="unreachable")
    result = dry_run(scenario)
    assert not result.success
    assert result.failure_phase == "transport"
    assert "the insertion start is unreachable" in result.reason
    assert "out of the arm's reach" in result.reason
    statuses = [row["status"] for row in result.rows]
    assert statuses == ["success", "success", "failed"] + ["skipped"] * (len(ROWS) - 3)
    for row in result.rows[3:]:
        assert row["reason"] == f"not run: transport failed: {result.reason}"
        assert row["duration_s"] == 0.0


def test_a_start_pose_in_collision_fails_the_pick_with_the_free_space_reason() -> None:
    scenario = Scenario(name="low", motion=MotionSpec(start_q=[0.0, 1.4, 0.0, 1.4, 0.0, 0.0, 0.0]))
    result = dry_run(scenario)
    assert not result.success
    assert result.failure_phase == "pick"
    assert result.reason.startswith("no path to the pregrasp: start invalid")
    assert [row["status"] for row in result.rows[2:]] == ["skipped"] * (len(ROWS) - 2)
