"""Studies on Dask: a real scheduler and two workers, resume, failures, rows, the paper's metric."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from trocar.experiments import ports
from trocar.experiments.directory import StudyDirectory, read_results
from trocar.experiments.execute import run_study
from trocar.experiments.jobs import build_scenario, execute
from trocar.experiments.paper_metric import paper_rcm_metric
from trocar.experiments.spec import RunSpec, StudyError, StudySpec, parse_sweep
from trocar.experiments.stats import pooled
from trocar.experiments.studies import finish_study
from trocar.rcm.metrics import rcm_error
from trocar.robots import scene
from trocar.scenario import ScenarioError

#: Columns that differ between runs of the same seeds by nature (who ran it, how long).
VOLATILE = {"worker", "run_wall_s"}


def port_study(box: list[float] | None = None) -> StudySpec:
    """Four cheap runs: the reach of the rp3b path from each named port (dense targets)."""
    extra = {"box": box} if box is not None else {}
    runs = tuple(
        RunSpec(
            run_id=name,
            job="port",
            scenario="rp3b",
            seed=0,
            options={"port": [*map(float, p), float(a)], **extra},
        )
        for name, p, a in zip(
            scene.PORT_NAMES, scene.PORT_POSITIONS, scene.PORT_ANGLES, strict=True
        )
    )
    return StudySpec(name="ports", runs=runs, options={"test": True})


def stable(rows: Any) -> list[dict[str, Any]]:
    return [{k: v for k, v in row.items() if k not in VOLATILE} for row in rows]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """A real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]  # the `dask` command of this interpreter
    common = {"env": {**os.environ}, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen(
        [
            *dask,
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
            "--dashboard-address",
            "127.0.0.1:0",
        ],
        **common,  # type: ignore[call-overload]
    )
    workers = [
        subprocess.Popen(
            [
                *dask,
                "worker",
                address,
                "--nthreads",
                "1",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--name",
                f"w{k}",
            ],
            **common,  # type: ignore[call-overload]
        )
        for k in range(2)
    ]
    try:
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for process in [*workers, scheduler]:
            process.terminate()
        for process in [*workers, scheduler]:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


def test_a_study_on_an_existing_cluster_uses_both_workers_and_equals_the_local_run(
    cluster: str, tmp_path: Path
) -> None:
    box = [0.45, -0.05, 1.15, 0.6, 0.12, 1.3]
    spec = port_study(box)
    remote = run_study(spec, tmp_path / "remote", scheduler=cluster)
    assert remote.workers == 2
    assert len({row["worker"] for row in remote.rows}) == 2  # both workers ran work
    local = run_study(spec, tmp_path / "local", workers=2)
    assert stable(remote.rows) == stable(local.rows)
    assert [row["run_id"] for row in remote.rows] == list(scene.PORT_NAMES)
    assert stable(read_results(tmp_path / "remote")) == stable(remote.rows)
    summary = finish_study(spec, remote, wall_s=1.0)
    assert json.loads((tmp_path / "remote" / "summary.json").read_text())["runs"] == 4
    assert summary["results"]["named"]["F2"]["n_targets"] == 64
    assert (tmp_path / "remote" / "report.html").read_text().count("<table>") >= 1


def test_workers_with_a_scheduler_is_one_clear_error(cluster: str, tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="--workers sizes the local cluster"):
        run_study(port_study(), tmp_path / "s", scheduler=cluster, workers=2)


def test_a_resumed_study_runs_only_what_is_left_and_records_a_failed_run(tmp_path: Path) -> None:
    runs = list(port_study().runs)
    runs[3] = RunSpec(
        run_id="broken",
        job="port",
        scenario="rp3b",
        seed=0,
        overrides={"wall.stifness": 100.0},
        options=dict(runs[3].options),
    )
    spec = StudySpec(name="ports", runs=tuple(runs), options={"test": True})
    first = run_study(spec, tmp_path / "s", workers=1, limit=2)
    assert [row["run_id"] for row in first.rows] == ["F1", "F2"]
    assert pq.read_table(tmp_path / "s" / "results.parquet").num_rows == 2
    kept = (tmp_path / "s" / "runs" / "F1" / "row.json").stat().st_mtime_ns
    second = run_study(spec, tmp_path / "s", workers=1)
    assert second.resumed == 2
    assert (tmp_path / "s" / "runs" / "F1" / "row.json").stat().st_mtime_ns == kept
    assert stable(second.rows[:2]) == stable(first.rows)
    broken = second.rows[3]
    assert broken["status"] == "error"
    assert "wall.stifness" in broken["error"]
    assert second.rows[2]["status"] == "success"  # the failure stopped nothing
    assert finish_study(spec, second)["runs_failed"] == 1
    other = port_study()
    with pytest.raises(StudyError, match="holds another study"):
        run_study(other, tmp_path / "s", workers=1)


def test_a_scenario_override_names_the_key_when_it_is_wrong() -> None:
    spec = RunSpec(run_id="x", job="run", scenario="rp3b", seed=3, overrides={"wall.stiffness": -1})
    with pytest.raises(ScenarioError, match=r"wall\.stiffness"):
        build_scenario(spec)
    good = RunSpec(
        run_id="x", job="run", scenario="rp3b", seed=3, overrides={"wall.stiffness": 900}
    )
    scenario = build_scenario(good)
    assert (scenario.wall.stiffness, scenario.seed) == (900.0, 3)
    assert parse_sweep("path.start=[0, 0, -0.1],[0, 0, -0.12]") == (
        "path.start",
        ([0, 0, -0.1], [0, 0, -0.12]),
    )
    assert parse_sweep("port.name=F2,F3") == ("port.name", ("F2", "F3"))
    with pytest.raises(StudyError, match="KEY=V1,V2"):
        parse_sweep("wall.stiffness")


def test_a_port_row_is_its_reach_computed_directly() -> None:
    row = execute(port_study().runs[1], "/nonexistent")
    assert row["status"] == "success", row["error"]
    assert row["worker"] == "local"
    assert row["n_targets"] == 21
    assert row["reachable_fraction"] == pytest.approx(row["n_reached"] / 21, abs=0)
    # The pivot planner solves rp3b at F2 with the elbow up (test_run): every point is reached.
    assert row["reachable_fraction"] == 1.0
    assert 0.0 < row["dexterity_min"] <= row["dexterity_mean"]
    # From F4 the path is more than the opening's 47 deg off the port axis: nothing is reached.
    far = execute(port_study().runs[3], "/nonexistent")
    assert far["n_reached"] == 0


def test_the_best_port_is_the_best_row_of_the_results(tmp_path: Path) -> None:
    rows = [
        {
            "run_id": f"port-{k:03d}",
            "status": "success",
            "reachable_fraction": f,
            "dexterity_min": d,
            "dexterity_mean": d,
            "n_reached": 0,
            "n_targets": 1,
            "port_x": 0.0,
            "port_y": 0.0,
            "port_z": 0.0,
            "port_rotation_x": 0.0,
        }
        for k, (f, d) in enumerate([(1.0, 0.02), (1.0, 0.05), (0.5, 0.09)])
    ]
    assert ports.summarise(rows)["best"]["run_id"] == "port-001"
    assert ports.summarise(rows)["full_reach"] == 2


def test_pooled_statistics_equal_those_of_all_samples_together() -> None:
    rng = np.random.default_rng(1)
    samples = [rng.normal(2.0, 0.5, n) for n in (10, 200, 37)]
    rows = [
        {
            "rcm.p.mean_m": s.mean(),
            "rcm.p.std_m": s.std(),
            "rcm.p.max_m": s.max(),
            "rcm.p.n": s.size,
        }
        for s in samples
    ]
    joined = np.concatenate(samples)
    stats = pooled(rows, "rcm.p")
    assert stats["n"] == joined.size
    assert stats["mean_m"] == pytest.approx(joined.mean(), rel=1e-12)
    assert stats["std_m"] == pytest.approx(joined.std(), rel=1e-10)
    assert stats["max_m"] == joined.max()


def test_the_papers_metric_on_a_synthetic_shaft_line_is_the_value_by_hand() -> None:
    # A vertical shaft through (3 mm, 4 mm, z), the trocar point at the origin: the line is
    # 5 mm away; the plane through the shaft and world x is y = 4 mm, 4 mm from the origin.
    O_F = np.zeros(3)
    tip, axis = np.array([0.003, 0.004, -0.1]), np.array([0.0, 0.0, -1.0])
    assert rcm_error(O_F, tip, axis) == pytest.approx(0.005, abs=1e-15)
    assert paper_rcm_metric(O_F, tip, axis) == pytest.approx(0.004, abs=1e-15)
    # Tilted by 30 deg about world x, the fulcrum 2 mm off along world x: the plane holds
    # world x, so the paper's metric sees nothing, while the line is 2 mm away.
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    axis = np.array([0.0, s, -c])
    O_F = np.array([0.002, 0.0, 0.0])
    tip = 0.08 * axis
    assert paper_rcm_metric(O_F, tip, axis) == pytest.approx(0.0, abs=1e-15)
    assert rcm_error(O_F, tip, axis) == pytest.approx(0.002, abs=1e-15)
    # 3 mm off along the plane's normal n = axis x e_x: the paper's metric sees all of it.
    n = np.cross(axis, [1.0, 0.0, 0.0])
    O_F = 0.003 * n / np.linalg.norm(n) + 0.05 * axis
    assert paper_rcm_metric(O_F, tip, axis) == pytest.approx(0.003, abs=1e-15)


def test_an_unknown_study_and_a_bad_job_are_clear_errors() -> None:
    with pytest.raises(StudyError, match="table1, table2, ports, sweep"):
        StudySpec(name="table3", runs=())
    with pytest.raises(StudyError, match="run, dry_run, port"):
        RunSpec(run_id="x", job="simulate", scenario="rp3b", seed=0)  # type: ignore[arg-type]


def test_study_directory_round_trips_its_definition(tmp_path: Path) -> None:
    spec = port_study([0.4, 0.0, 1.1, 0.6, 0.1, 1.3])
    directory = StudyDirectory(tmp_path / "d")
    directory.prepare(spec)
    assert directory.load().to_dict() == spec.to_dict()
    directory.prepare(spec)  # the same study again: fine


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["study", "table3"], "table1, table2, ports, sweep"),
        (["study", "sweep"], "KEY=V1,V2"),
        (["study", "table1", "wall.stiffness=1,2"], "`trocar study sweep` only"),
        (["study", "sweep", "wall.stiffness"], "KEY=V1,V2"),
        (["study", "ports", "--box", "1,2,3"], "x0,y0,z0,x1,y1,z1"),
        (["study", "table1", "--mode", "fast"], "physics or kinematic"),
    ],
)
def test_bad_study_arguments_exit_2_with_one_line(args: list[str], message: str) -> None:
    from typer.testing import CliRunner

    from trocar.cli.app import app

    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_table2_times_count_planned_runs_and_success_counts_all_runs() -> None:
    from trocar.experiments import table2

    rows = [
        {"option.planner": "rrtconnect", "plan.pivot.status": s, "plan.pivot.planning_time_s": t}
        for s, t in (("success", 0.1), ("success", 0.3), ("failed", 0.5), ("skipped", 0.0))
    ]
    pivot = table2.summarise(rows)["rrtconnect"]["pivot"]
    assert pivot["time_s"]["n"] == 3
    assert pivot["time_s"]["mean"] == pytest.approx(0.3, abs=1e-15)
    assert pivot["time_s"]["std"] == pytest.approx(0.2, abs=1e-15)  # ddof 1
    assert pivot["success"] == 0.5
    assert pivot["planner"] == "pivot"
    assert table2.summarise(rows)["rrtconnect"]["pick"]["planner"] == "rrtconnect"


def test_a_sweep_groups_rows_by_value_and_table1_pools_its_runs() -> None:
    from trocar.experiments import sweep, table1

    spec = sweep.define(key="wall.stiffness", values=[100, 500], runs=2, mode="kinematic")
    assert [r.overrides["wall.stiffness"] for r in spec.runs] == [100, 100, 500, 500]
    assert len({r.run_id for r in spec.runs}) == 4
    rows = [
        {"param.wall.stiffness": v, "status": st, "wall_force_max_n": f}
        for v, st, f in ((100, "success", 1.0), (100, "success", 3.0), (500, "failed", 9.0))
    ]
    per_value = sweep.summarise(rows, key="wall.stiffness", values=[100, 500])["per_value"]
    assert per_value[0]["metrics"]["wall_force_max_n"]["mean"] == 2.0
    assert per_value[0]["success"] == 1.0
    assert per_value[1]["success"] == 0.0
    assert per_value[1]["metrics"]["wall_force_max_n"]["n"] == 0
    one = {"status": "success", "rcm.pivoting.mean_m": 1e-7, "rcm.pivoting.std_m": 0.0}
    one |= {"rcm.pivoting.n": 10, "rcm.pivoting.max_m": 1e-7}
    two = {**one, "rcm.pivoting.mean_m": 3e-7, "rcm.pivoting.max_m": 3e-7}
    ours = table1.summarise([one, two])["pivoting"]["ours"]
    assert ours["mean_m"] == pytest.approx(2e-7, rel=1e-12)
    assert ours["std_m"] == pytest.approx(1e-7, rel=1e-9)
    assert ours["n"] == 20


@pytest.mark.parametrize("name", ["table1", "table2", "sweep"])
def test_every_study_writes_its_summary_report_and_figures(name: str, tmp_path: Path) -> None:
    from trocar.experiments import sweep, table1, table2
    from trocar.experiments.execute import StudyRun

    row: dict[str, Any] = {"run_id": "seed-0000", "seed": 0, "status": "success", "worker": "w"}
    for part, mean in (("pivoting", 5e-8), ("still", 4e-8)):
        row |= {f"rcm.{part}.mean_m": mean, f"rcm.{part}.std_m": 1e-8, f"rcm.{part}.n": 100}
        row |= {f"paper_metric.{part}.mean_m": mean / 3, f"paper_metric.{part}.std_m": 1e-9}
        row |= {f"paper_metric.{part}.n": 100}
    row |= {"option.planner": "rrtconnect", "param.wall.stiffness": 500, "wall_force_max_n": 0.1}
    for phase in table2.PHASES:
        row |= {f"plan.{phase}.status": "success", f"plan.{phase}.planning_time_s": 0.01}
    spec = {
        "table1": table1.define(runs=1),
        "table2": table2.define(runs=1),
        "sweep": sweep.define(key="wall.stiffness", values=[500]),
    }[name]
    directory = StudyDirectory(tmp_path / name)
    directory.prepare(spec)
    summary = finish_study(spec, StudyRun(directory=directory, rows=(row,), resumed=0, workers=1))
    assert summary["runs_failed"] == 0
    assert summary["workers"] == ["w"]
    html = (directory.root / "report.html").read_text()
    assert "<table>" in html
    assert "<img" in html
    assert len(list((directory.root / "figures").glob("*.png"))) == 1
    on_disk = json.loads((directory.root / "summary.json").read_text())
    assert on_disk["study"] == name
    if name == "table1":
        assert "<td>0.05</td>" in html  # ours, pivoting mean in um
        assert "<td>2.11</td>" in html  # the paper's


def test_a_resumed_study_tells_its_progress_the_finished_runs_first(tmp_path: Path) -> None:
    spec = port_study()
    run_study(spec, tmp_path / "s", workers=1, limit=2)
    started: list[tuple[list[str], int]] = []
    done: list[int] = []
    run_study(
        spec,
        tmp_path / "s",
        workers=1,
        on_start=lambda rows, total: started.append(([str(r["run_id"]) for r in rows], total)),
        on_row=lambda row, n, total: done.append(n),
    )
    assert started == [(["F1", "F2"], 4)]
    assert sorted(done) == [3, 4]


def test_the_bench_compares_each_runs_series_bytes_on_one_and_two_workers(tmp_path: Path) -> None:
    from trocar.bench.study import same_series
    from trocar.experiments import table1

    runs = table1.define(runs=2).runs
    for workers in (1, 2):
        for run in runs:
            folder = tmp_path / f"table1-{workers}-workers" / "runs" / run.run_id
            folder.mkdir(parents=True)
            (folder / "timeseries.parquet").write_bytes(run.run_id.encode())
    assert same_series(tmp_path, runs)
    changed = tmp_path / "table1-2-workers" / "runs" / runs[1].run_id / "timeseries.parquet"
    changed.write_bytes(b"other")
    assert not same_series(tmp_path, runs)
    changed.unlink()
    assert not same_series(tmp_path, runs)
