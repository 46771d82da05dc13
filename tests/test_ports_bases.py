"""The ports study over a grid of robot bases, checked against independent reach computations."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from trocar.cli.app import app
from trocar.experiments import ports
from trocar.experiments.directory import read_results
from trocar.experiments.execute import run_study
from trocar.experiments.jobs import build_scenario, execute
from trocar.experiments.reach import base_pose, path_targets, port_pose, reach_points
from trocar.experiments.spec import RunSpec, StudyError
from trocar.experiments.studies import finish_study
from trocar.kinematics import fk
from trocar.rcm.pivot.types import PivotOptions, joint_bounds
from trocar.robots import iiwa14, scene

F2 = [*map(float, scene.PORT_POSITIONS[1]), float(scene.PORT_ANGLES[1])]


def port_run(base: list[float] | None) -> dict[str, Any]:
    options: dict[str, Any] = {"port": F2} | ({} if base is None else {"base": base})
    return execute(RunSpec("F2", "port", "rp3b", 0, options=options), "/nonexistent")


def test_a_base_grid_is_one_run_per_port_and_base_with_the_base_in_its_options() -> None:
    grid = ports.base_grid([-0.1, 0.0], [0.0, 0.1, 0.2])
    assert grid[1] == [-0.1, 0.1, float(scene.X_WB[2, 3])]
    spec = ports.define(n_x=2, n_arc=3, bases=grid)
    assert len(spec.runs) == 6 * (2 * 3 + 4)
    run = next(r for r in spec.runs if r.run_id == "port-004-base-05")
    assert run.options["base"] == [0.0, 0.2, 1.0]
    assert spec.options["bases"] == grid
    assert [r.run_id for r in ports.define(n_x=2, n_arc=3).runs][-4:] == ["F1", "F2", "F3", "F4"]
    with pytest.raises(StudyError, match="base y"):
        ports.base_grid([0.0], [])


def test_every_point_reached_from_a_moved_base_is_a_joint_solution_through_the_port() -> None:
    """Forward kinematics of each solution, independent of the IK that found it."""
    scenario = build_scenario(RunSpec("F2", "port", "rp3b", 0))
    targets = path_targets(scenario)
    X_WB = base_pose(np.array([0.06, -0.04, 1.0]))
    X_WF, X_ET = port_pose(np.array(F2)), scenario.instrument.X_ET
    dexterity, q = reach_points(X_WF, targets, X_ET, scenario.instrument.max_insertion, X_WB)
    reached = dexterity > 0
    assert reached.sum() >= 2
    lo, hi = joint_bounds(PivotOptions(elbow_up=True))
    for k in np.flatnonzero(reached):
        X_WT = X_WB @ fk(q[k]) @ X_ET
        np.testing.assert_allclose(X_WT[:3, 3], targets[k], atol=1e-9)  # the tip on the target
        shaft = X_WT[:3, 2]
        to_port = X_WF[:3, 3] - X_WT[:3, 3]
        assert np.linalg.norm(to_port - shaft * (shaft @ to_port)) < 1e-9  # through the port
        assert np.any(np.all((q[k] >= lo) & (q[k] <= hi), axis=1))  # inside the bounds
        assert abs(q[k][1]) <= np.pi / 2  # elbow up
    assert np.isnan(q[~reached]).all()
    row = port_run([0.06, -0.04, 1.0])
    assert row["n_reached"] == reached.sum()
    assert (row["base_x"], row["base_y"], row["base_z"]) == (0.06, -0.04, 1.0)


def test_a_base_too_far_from_every_target_reaches_none_as_the_arms_length_says() -> None:
    """The tip is at most shoulder-elbow + elbow-wrist + wrist-flange + flange-tip from the
    shoulder: a base farther than that from every target point reaches none of them."""
    scenario = build_scenario(RunSpec("F2", "port", "rp3b", 0))
    targets = path_targets(scenario)
    reach = (
        iiwa14.D_SE + iiwa14.D_EW + iiwa14.D_WF + np.linalg.norm(scenario.instrument.X_ET[:3, 3])
    )
    for base, expect_none in (([-1.2, 0.0, 1.0], True), ([0.0, 0.0, 1.0], False)):
        shoulder = np.array(base) + np.array([0.0, 0.0, iiwa14.D_BS])
        beyond = np.linalg.norm(targets - shoulder, axis=1) > reach
        assert beyond.all() == expect_none
        row = port_run(base)
        assert row["status"] == "success"
        if expect_none:
            assert row["n_reached"] == 0
        else:  # the scene's base: the pivot planner solves rp3b at F2 (test_study)
            assert row["reachable_fraction"] == 1.0


def test_the_best_pair_is_the_best_row_over_every_base(tmp_path: Path) -> None:
    rows = []
    for j, (bx, scores) in enumerate([(0.0, [(1.0, 0.02), (0.5, 0.3)]), (0.1, [(1.0, 0.04)])]):
        for k, (f, d) in enumerate(scores):
            rows.append(
                {
                    "run_id": f"port-{k:03d}-base-{j:02d}",
                    "status": "success",
                    "reachable_fraction": f,
                    "dexterity_min": d,
                    "dexterity_mean": d,
                    "n_reached": int(f * 4),
                    "n_targets": 4,
                    **{f"port_{c}": 0.5 for c in ("x", "y", "z", "rotation_x")},
                    **{"base_x": bx, "base_y": 0.0, "base_z": 1.0},
                }
            )
        rows.append({**rows[-1], "run_id": f"F2-base-{j:02d}", "dexterity_min": 0.01 * (j + 1)})
    summary = ports.summarise(rows)
    assert summary["best"]["run_id"] == "port-000-base-01"
    assert summary["best_base"] == [0.1, 0.0, 1.0]
    assert summary["named"]["F2"]["run_id"] == "F2-base-01"  # at the best base
    assert [b["full_reach"] for b in summary["bases"]] == [1, 1]
    assert [b["best"]["run_id"] for b in summary["bases"]] == [
        "port-000-base-00",
        rows[3]["run_id"],
    ]
    assert len(ports.tables(summary)) == 2
    names = [name for name, _ in ports.figures(rows, summary, tmp_path)]
    assert names == ["ports_heatmap.png", "ports_bases.png"]
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)


def test_a_small_base_grid_study_writes_the_best_pair_of_its_results(tmp_path: Path) -> None:
    grid = ports.base_grid([-0.05, 0.05], [0.0])
    spec = ports.define(n_x=2, n_arc=3, bases=grid)
    run = run_study(spec, tmp_path / "ports", workers=1)
    summary = finish_study(spec, run)
    assert summary["runs_failed"] == 0
    rows = read_results(tmp_path / "ports")
    assert len(rows) == len(spec.runs)
    candidates = [r for r in rows if r["run_id"].startswith("port-")]
    best = max(
        candidates,
        key=lambda r: (r["reachable_fraction"], r["dexterity_min"], r["dexterity_mean"]),
    )
    assert summary["results"]["best"]["run_id"] == best["run_id"]
    assert summary["results"]["best_base"] == [best["base_x"], best["base_y"], best["base_z"]]
    html = (tmp_path / "ports" / "report.html").read_text()
    assert "ports_bases.png" in html
    assert "Robot base positions" in html


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["ports", "--base-x", "0,zero"], "--base-x"),
        (["ports", "--box", "0,0,1"], "--box"),
        (["table1", "--base-y", "0.1"], "ports` only"),
    ],
)
def test_bad_base_options_exit_2_naming_the_option(
    args: list[str], message: str, tmp_path: Path
) -> None:
    result = CliRunner().invoke(app, ["study", *args, "--out", str(tmp_path / "study")])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "study").exists()  # refused before anything ran
