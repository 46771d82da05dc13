"""`trocar run --mode physics` on rp3b: one shared run, checked against its own files.

What the run shows (measured, seed 0, RCM loop on, the default): the grasp holds with force
closure, the arm carries the instrument above port F2 (the instrument shifts 0.7 mm in the hand as
it turns from horizontal to nearly vertical), the tool is measured again and the shaft ends the
approach 1.7 um from the trocar point. The RCM loop re-measures the tool-in-hand transform from the
tracker every 10 ms and an integral removes the rest: pivoting RCM error mean 0.033 um, max
0.29 um; still 0.016 um. The instrument is then put back 1.03 mm from where it was picked and the
arm returns home, with the hand clear of it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from trocar.results.metrics import RCM_PHASES
from trocar.robots import bh282
from trocar.scenario import load_scenario, resolve_scenario, scenario_from_text
from trocar.sim import World
from trocar.task import run_scenario
from trocar.task.context import INSTRUMENT, PhysicsOptions

pytestmark = pytest.mark.filterwarnings("error")


def read(run_dir: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    summary = json.loads((run_dir / "summary.json").read_text())
    table = pq.read_table(run_dir / "timeseries.parquet")  # plain pyarrow, no trocar reader
    columns: dict[str, np.ndarray] = {}
    for name in table.column_names:
        values = table.column(name).to_pylist()
        columns[name] = np.array(values) if name == "phase" else np.array(values, dtype=np.float64)
    return summary, columns


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], Any]:
    out = tmp_path_factory.mktemp("phys") / "rp3b"
    run_scenario(load_scenario(resolve_scenario("rp3b")), mode="physics", out=out)
    summary, ts = read(out)
    return out, summary, ts


def test_the_run_directory_is_complete(run) -> None:  # type: ignore[no-untyped-def]
    out, summary, ts = run
    assert {p.name for p in out.iterdir()} >= {
        "scenario.toml",
        "summary.json",
        "timeseries.parquet",
    }
    assert summary["mode"] == "physics"
    assert summary["status"] in ("success", "failed")
    assert summary["columns"] == list(ts)
    kinematic = ["t", "phase", "tip_x", "axis_x", "fulcrum_x", "flange_x", "tip_ref_x", "e_rcm"]
    assert set(kinematic) <= set(ts)
    logged = {"wall_force", "slip_m", "slip_rad", "rim_force", *(f"tau{j}" for j in range(1, 8))}
    assert logged <= set(ts)
    in_port = np.isin(ts["phase"], [*RCM_PHASES, "approach"])
    assert summary["rim_force_max_n"] == pytest.approx(ts["rim_force"][in_port].max(initial=0.0))
    names = [row["name"] for row in summary["phases"]]
    assert names[:3] == ["home", "pick", "transport"]
    assert (out / "report.html").is_file()
    assert names[-2:] == ["place", "home"]
    for key in ("controller_tick_p50_s", "controller_tick_p99_s", "real_time_factor"):
        assert summary[key] > 0.0
    assert summary["rcm_loop"] == "on"


def test_the_summary_matches_the_time_series(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    for name in ("insertion", "pivot", "retraction"):
        stats = summary["rcm"]["per_phase"][name]
        e = ts["e_rcm"][ts["phase"] == name]
        assert stats["n"] == e.size
        assert stats["mean_m"] == pytest.approx(e.mean(), rel=1e-9)
        assert stats["max_m"] == pytest.approx(e.max(), rel=1e-9)
    constrained = np.isin(ts["phase"], RCM_PHASES)
    assert summary["wall_force_max_n"] == pytest.approx(ts["wall_force"][constrained].max())
    # The slip is float32 in the file: its values there are within 2^-24 of the summary's.
    assert summary["grasp"]["slip_max_m"] >= np.nanmax(ts["slip_m"]) * (1 - 2**-23)
    for name, value in summary["grasp"]["slip_max_m_per_phase"].items():
        assert value == pytest.approx(np.nanmax(ts["slip_m"][ts["phase"] == name]))
    assert summary["duration_s"] == pytest.approx(ts["t"][-1])
    # One row per tick, 1 ms apart, from the first move of the pick to the end of the run.
    np.testing.assert_allclose(np.diff(ts["t"]), 1e-3, atol=1e-9)
    rows = {row["name"]: row for row in summary["phases"] if row["name"] != "still"}
    for name in ("pick", "transport", "pivot", "place"):
        assert rows[name]["samples"] == (ts["phase"] == name).sum()


def test_the_instrument_is_held_only_by_contacts() -> None:
    with World() as world:
        m = world.model
        body = m.body(INSTRUMENT).id
        assert m.body_parentid[body] == 0
        assert m.jnt_type[m.body_jntadr[body]] == 0  # free joint
        hand = ["bh_spread_mirror", *(lock for lock, _ in bh282.LOCKS)]  # see test_grasp_physics
        assert [m.equality(i).name for i in range(m.neq)] == hand


def test_the_grasp_succeeds_with_force_closure_and_no_warnings(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, _ = run
    grasp = summary["grasp"]
    assert grasp["success"]
    assert grasp["force_closure"]
    assert grasp["epsilon"] > 0.1  # measured 0.203
    assert summary["mujoco_warnings"] == 0


def test_the_shaft_starts_the_insertion_on_the_port_axis(run) -> None:  # type: ignore[no-untyped-def]
    _, _, ts = run
    # After the re-measurement above the port the shaft line passes 0.4 mm from the trocar point at
    # the start of the short approach and 1.1 um at its end (measured); the transport's shift of
    # the instrument in the hand is absorbed by the new X_ET.
    e = ts["e_rcm"][ts["phase"] == "approach"]
    assert np.isfinite(e).all()
    assert e[-1] < 2e-5
    assert ts["e_rcm"][ts["phase"] == "insertion"][:10].max() < 2e-5


def test_every_phase_completes_with_the_instrument_held(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    assert summary["status"] == "success", summary.get("failure")
    run_rows = summary["phases"]
    assert [row["name"] for row in run_rows] == [
        "home",
        "pick",
        "transport",
        "approach",
        "insertion",
        "pivot",
        "still",
        "pivot_reverse",
        "still",
        "retraction",
        "place",
        "home",
    ]
    assert all(row["status"] == "success" for row in run_rows)
    # Held from the end of closing to the release: slip is logged until then and NaN after.
    held = np.isfinite(ts["slip_m"])
    first, last = np.flatnonzero(held)[[0, -1]]
    assert held[first : last + 1].all()
    assert set(ts["phase"][:first]) == {"pick"}
    assert set(ts["phase"][last + 1 :]) == {"place", "home"}
    # Measured: 0.7 mm in the transport, 0.034 mm of range in the port, 1.48 mm on the way back
    # to the table (the arm turns the instrument back at the scenario's joint speeds).
    assert np.nanmax(ts["slip_m"]) < 3e-3
    assert summary["grasp"]["slip_in_port_range_m"] < 1e-3
    assert summary["rcm_loop_ik_failures"] == 0


def test_every_free_space_move_is_planned_clear_of_the_scene_and_of_singularities(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    moves = summary["free_space"]
    # The vision pick moves three times: to the scan pose, the servo start, the pregrasp.
    assert set(moves) == {
        "pick_scan",
        "pick_approach",
        "pick_pregrasp",
        "transport",
        "place",
        "home",
    }
    for name, move in moves.items():
        assert move["success"], (name, move["reason"])
        # Re-checked every 1 mm of motion of any point of the arm, hand and held instrument.
        assert move["min_clearance_m"] >= 0.005, name
        assert move["recheck_states"] > 0
    # The planner's manipulability floor (5e-3) keeps the free moves away from singular
    # configurations (the stretched elbow q4 = 0 among them): measured 0.0137 at the least (a
    # straight joint move from the old start pose to the approach passed q4 = 0, at 2e-5).
    assert summary["manipulability"]["min"] > 5e-3
    assert ts["manipulability"].min() > 5e-3


def test_the_pivoting_rcm_error_is_bounded(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    pivoting = summary["rcm"]["pivoting"]
    # Measured (seed 0, deterministic): mean 0.033 um, max 0.29 um; still 0.016 um. The bounds
    # leave a factor of about 3 for a change of platform or of the MuJoCo build.
    assert pivoting["mean_m"] < 2e-7
    assert pivoting["max_m"] < 1e-6
    assert summary["rcm"]["still"]["mean_m"] < 1.5e-7
    # The wall barely needs to push: |f| = lambda e_s stays under 1 mN in the pivot (0.16 mN).
    pivot = np.isin(ts["phase"], ["pivot", "pivot_reverse"])
    assert ts["wall_force"][pivot].max() < 1e-3


def test_the_instrument_is_put_back_where_it_was_picked(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    place = summary["place"]
    assert place["success"], place["reason"]
    # Measured 0.97 mm (the slip it gathered in the hand is measured and planned for; what it
    # gathers on the way down is not), 0.36 mrad; resting at its height on the table.
    assert place["position_error_m"] < 2e-3
    assert place["rotation_error_rad"] < 0.01
    assert abs(place["height_error_m"]) < 2e-4
    assert place["hand_contacts_after_rise"] == 0
    assert summary["home"]["hand_contacts"] == 0
    # The arm is back at the scenario's start.
    q_end = np.array([ts[f"q{j}"][-1] for j in range(1, 8)])
    start_q = np.array(load_scenario(resolve_scenario("rp3b")).motion.start_q)
    assert np.abs(q_end - start_q).max() < 2e-3


def test_the_wall_force_column_is_lambda_e_s_where_the_shaft_crosses_the_wall(run) -> None:  # type: ignore[no-untyped-def]
    _, summary, ts = run
    active = ts["wall_active"] > 0.5
    assert active.sum() > 100  # measured 28 s of the shaft in the wall
    stiffness = summary["wall_stiffness_n_per_m"]
    # rtol: both columns are float32 in the file, each rounded by up to 2^-24 of its value;
    # atol: the wall model's force and lambda e_s differ by up to 1e-13 N (measured 8e-14 N).
    np.testing.assert_allclose(
        ts["wall_force"][active], stiffness * ts["e_s"][active], rtol=2**-22, atol=1e-12
    )
    assert np.all(ts["wall_force"][~active] == 0.0)


def test_a_grasp_that_closes_on_nothing_fails_with_a_complete_run_directory(
    tmp_path: Path,
) -> None:
    out = tmp_path / "missed"
    # The grasp is planned 0.15 m beside the handle: the fingers close on nothing.
    missed = PhysicsOptions(grasp_pose_error=(0.0, 0.15, 0.0), perception="ground-truth")
    scenario = load_scenario(resolve_scenario("rp3b"))
    result = run_scenario(scenario, mode="physics", out=out, physics_options=missed)
    summary, ts = read(out)
    assert result.status == "failed"
    assert summary["status"] == "failed"
    assert summary["failure"]["phase"] == "pick"
    assert "no contact" in summary["failure"]["reason"]
    assert not summary["grasp"]["success"]
    assert summary["grasp"]["epsilon"] == 0.0
    # The ticks of the pick are logged up to the failed closing; nothing after it.
    assert set(ts["phase"]) == {"pick"}
    assert summary["columns"] == list(ts)
    assert (out / "scenario.toml").is_file()
    assert (out / "report.html").is_file()
    statuses = {row["name"]: row["status"] for row in summary["phases"]}
    assert statuses["pick"] == "failed"
    assert statuses["pivot"] == "skipped"


def test_a_task_the_measured_grasp_cannot_reach_fails_in_the_transport(tmp_path: Path) -> None:
    # A port 2.5 m from the robot: no roll of the tip frame brings the insertion start into reach.
    far = scenario_from_text(
        """
        name = "far"
        [port]
        name = "custom"
        position = [2.5, 0.0, 1.2]
        [path]
        kind = "line"
        p1 = [0.0, 0.0, -0.1]
        p2 = [0.0, 0.05, -0.1]
        """
    )
    out = tmp_path / "far"
    result = run_scenario(far, mode="physics", out=out)
    summary, ts = read(out)
    assert result.status == "failed"
    assert summary["failure"]["phase"] == "transport"
    assert "cannot be planned with the measured grasp" in summary["failure"]["reason"]
    assert summary["grasp"]["success"]
    statuses = {row["name"]: row["status"] for row in summary["phases"]}
    assert statuses["pick"] == "success"
    assert statuses["transport"] == "failed"
    assert statuses["pivot"] == "skipped"
    assert statuses["place"] == "skipped"
    assert set(ts["phase"]) == {"pick"}
    assert summary["columns"] == list(ts)
