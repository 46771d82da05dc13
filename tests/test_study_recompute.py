"""Every number of a study's report comes from results.parquet, every row from its run directory."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from trocar.experiments import ports, sweep, table1, table2
from trocar.experiments.directory import StudyDirectory, read_results
from trocar.experiments.execute import StudyRun, run_study
from trocar.experiments.jobs import execute, run_row
from trocar.experiments.spec import RunSpec
from trocar.experiments.studies import finish_study, recompute
from trocar.task.rundir import plain


def as_json(value: Any) -> Any:
    return json.loads(json.dumps(plain(value)))


def synthetic_rows() -> list[dict[str, Any]]:
    """Three runs with different numbers (one failed), as a table1, table2 or sweep row."""
    rows = []
    for k, (status, scale) in enumerate((("success", 1.0), ("success", 3.0), ("failed", 7.0))):
        row: dict[str, Any] = {"run_id": f"seed-{k:04d}", "seed": k, "status": status}
        row |= {"worker": f"tcp://127.0.0.1:{4000 + k % 2}", "error": None}
        for part, mean in (("pivoting", 5e-8), ("still", 4e-8)):
            row |= {f"rcm.{part}.mean_m": mean * scale, f"rcm.{part}.std_m": 1e-8 * scale}
            row |= {f"rcm.{part}.n": 100 + k, f"rcm.{part}.max_m": 2 * mean * scale}
            row |= {f"paper_metric.{part}.mean_m": mean / 3 * scale}
            row |= {f"paper_metric.{part}.std_m": 1e-9 * scale, f"paper_metric.{part}.n": 100 + k}
        row |= {"option.planner": ("rrtconnect", "rrtstar")[k % 2], "wall_force_max_n": scale}
        row |= {"param.wall.stiffness": (100, 100, 500)[k]}
        for phase in table2.PHASES:
            row |= {f"plan.{phase}.status": status, f"plan.{phase}.planning_time_s": 0.01 * scale}
        rows.append(row)
    return rows


@pytest.mark.parametrize("name", ["table1", "table2", "sweep"])
def test_the_summary_is_recomputed_from_results_parquet_alone(name: str, tmp_path: Path) -> None:
    spec = {
        "table1": table1.define(runs=3),
        "table2": table2.define(runs=3),
        "sweep": sweep.define(key="wall.stiffness", values=[100, 500]),
    }[name]
    directory = StudyDirectory(tmp_path / name)
    directory.prepare(spec)
    rows = tuple(synthetic_rows())
    directory.write_results(rows)
    summary = finish_study(spec, StudyRun(directory=directory, rows=rows, resumed=0, workers=2))
    on_disk = json.loads((directory.root / "summary.json").read_text())
    assert on_disk["results"] == as_json(recompute(directory.root))
    assert summary["runs_failed"] == 1
    assert on_disk["failures"][0]["run_id"] == "seed-0002"
    assert on_disk["workers"] == ["tcp://127.0.0.1:4000", "tcp://127.0.0.1:4001"]


def test_a_ports_study_is_recomputed_from_its_results(tmp_path: Path) -> None:
    spec = ports.define(n_x=2, n_arc=2)
    run = run_study(spec, tmp_path / "ports", workers=1)
    finish_study(spec, run)
    on_disk = json.loads((tmp_path / "ports" / "summary.json").read_text())
    assert on_disk["results"] == as_json(recompute(tmp_path / "ports"))
    assert on_disk["results"]["candidates"] == 4


def test_a_run_row_is_recomputed_from_its_run_directory(tmp_path: Path) -> None:
    """A kinematic table1 run: its row in results.parquet is its summary.json and series."""
    spec = RunSpec(
        run_id="seed-0003",
        job="run",
        scenario="rp3b",
        seed=3,
        options={"mode": "kinematic", "perception": "ground-truth"},
    )
    directory = StudyDirectory(tmp_path / "study")
    row = execute(spec, str(directory.runs))
    assert row["status"] == "success", row["error"]
    directory.root.mkdir(parents=True, exist_ok=True)
    directory.write_results([row])
    stored = read_results(directory.root)[0]
    run_dir = directory.runs / "seed-0003"
    again = run_row(json.loads((run_dir / "summary.json").read_text()), run_dir)
    assert again.keys() <= stored.keys()
    for key, value in again.items():
        assert stored[key] == value, key
    assert stored["paper_metric.pivoting.n"] == stored["rcm.pivoting.n"] > 0
