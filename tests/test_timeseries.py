"""The run's time series as Parquet: exact round trip, plain pyarrow reading, CSV export, rows."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from trocar.cli.app import app
from trocar.experiments.jobs import run_row
from trocar.results.series import TIMESERIES, read_timeseries
from trocar.scenario import load_scenario, resolve_scenario
from trocar.task import run_scenario
from trocar.task.run import RunResult
from trocar.task.writer import is_exact, metrics_of, timeseries_columns


@pytest.fixture(scope="module")
def kinematic_run(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    out = tmp_path_factory.mktemp("ts") / "rp3b"
    result = run_scenario(load_scenario(resolve_scenario("rp3b")), mode="kinematic", out=out)
    assert result.status == "success"
    return result


def test_the_parquet_round_trip_equals_the_in_memory_log(kinematic_run: RunResult) -> None:
    record = kinematic_run.record
    expected = timeseries_columns(record, metrics_of(record))
    ts, notes = read_timeseries(kinematic_run.run_dir)
    assert ts is not None
    assert notes == []
    assert ["t", "phase", *(c for c in ts.columns if c != "t")] == list(expected)
    assert np.array_equal(ts.phase, expected["phase"])
    exact = 0
    for name, values in expected.items():
        if name == "phase":
            continue
        stored = np.asarray(values, dtype=np.float64)
        if is_exact(name):
            exact += 1
            assert np.array_equal(ts[name], stored, equal_nan=True), name  # bit for bit
        else:
            rounded = stored.astype(np.float32).astype(np.float64)
            assert np.array_equal(ts[name], rounded, equal_nan=True), name
    assert exact == 1 + 3 + 3 + 3 + 1  # t, tip, axis, fulcrum, e_rcm


def test_plain_pyarrow_reads_the_file_with_its_types(kinematic_run: RunResult) -> None:
    table = pq.read_table(kinematic_run.run_dir / TIMESERIES)
    schema = table.schema
    assert pa.types.is_dictionary(schema.field("phase").type)
    assert schema.field("e_rcm").type == pa.float64()
    assert schema.field("tip_x").type == pa.float64()
    assert schema.field("qd1").type == pa.float32()
    meta = pq.read_metadata(kinematic_run.run_dir / TIMESERIES)
    assert meta.row_group(0).column(0).compression == "ZSTD"
    summary = json.loads((kinematic_run.run_dir / "summary.json").read_text())
    assert table.column_names == summary["columns"]


def test_export_csv_writes_the_same_numbers(kinematic_run: RunResult, tmp_path: Path) -> None:
    out = tmp_path / "series.csv"
    result = CliRunner().invoke(
        app, ["export", str(kinematic_run.run_dir), "--csv", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    parquet, _ = read_timeseries(kinematic_run.run_dir)
    csv, notes = read_timeseries(out)
    assert parquet is not None
    assert csv is not None
    assert notes == []
    assert list(csv.columns) == list(parquet.columns)
    for name in parquet.columns:
        assert np.array_equal(csv[name], parquet[name], equal_nan=True), name
    assert np.array_equal(csv.phase, parquet.phase)
    missing = CliRunner().invoke(app, ["export", str(tmp_path / "none"), "--csv"])
    assert missing.exit_code == 2
    no_format = CliRunner().invoke(app, ["export", str(kinematic_run.run_dir)])
    assert no_format.exit_code == 2
    assert "--csv" in no_format.output


def test_a_run_row_is_its_summary_and_the_papers_metric_of_its_series(
    kinematic_run: RunResult,
) -> None:
    row = run_row(kinematic_run.summary, kinematic_run.run_dir)
    rcm = kinematic_run.summary["rcm"]["pivoting"]
    assert row["rcm.pivoting.mean_m"] == rcm["mean_m"]
    assert row["rcm.pivoting.n"] == row["paper_metric.pivoting.n"] == rcm["n"]
    # One component of the error vector: never more than its length, sample by sample.
    assert row["paper_metric.pivoting.max_m"] <= rcm["max_m"] * (1 + 1e-9)
    assert row["paper_metric.pivoting.mean_m"] <= rcm["mean_m"] * (1 + 1e-9)
    assert row["plan.pivot.status"] == "success"
    assert row["plan.still_2.status"] == "success"


def synthetic_columns(n: int = 400) -> dict[str, np.ndarray]:
    """A smooth signal, a value held for the whole run, a column on every 10th row, phases."""
    t = np.arange(n) * 1e-3
    sparse = np.where(np.arange(n) % 10 == 0, np.cos(t), np.nan)
    held = np.full(n, 0.53)
    phase = np.where(t < 0.2, "pick", "pivot")
    return {"t": t, "phase": phase, "smooth": np.sin(3 * t), "held": held, "sparse": sparse}


def test_the_encoding_stores_gaps_as_nulls_held_values_in_a_dictionary_and_is_deterministic(
    tmp_path: Path,
) -> None:
    from trocar.results.series_parquet import parquet_bytes

    data = synthetic_columns()
    first = parquet_bytes(data, exact=["t", "held"], sparse=["sparse"])
    assert parquet_bytes(data, exact=["t", "held"], sparse=["sparse"]) == first  # same bytes
    path = tmp_path / TIMESERIES
    path.write_bytes(first)
    table = pq.read_table(path)
    assert table.column("sparse").null_count == 400 - 40
    assert table.column("smooth").null_count == 0
    assert table.schema.field("held").type == pa.float64()
    assert table.schema.field("smooth").type == pa.float32()
    group = pq.read_metadata(path).row_group(0)
    column = {group.column(i).path_in_schema: group.column(i) for i in range(group.num_columns)}
    assert "RLE_DICTIONARY" in column["held"].encodings
    assert "BYTE_STREAM_SPLIT" in column["smooth"].encodings
    assert "BYTE_STREAM_SPLIT" not in column["held"].encodings
    ts, notes = read_timeseries(path)
    assert ts is not None
    assert notes == []
    assert np.array_equal(ts["sparse"], data["sparse"].astype(np.float32), equal_nan=True)
    assert np.array_equal(ts["held"], data["held"])
    assert np.array_equal(ts["t"], data["t"])
    assert list(ts.phase) == list(data["phase"])


def test_a_value_held_for_the_run_costs_a_small_fraction_of_a_changing_one() -> None:
    from trocar.results.series_parquet import parquet_bytes

    n = 20000
    rng = np.random.default_rng(0)
    noise = {"t": np.arange(n) * 1e-3, "phase": np.full(n, "pivot"), "x": rng.normal(size=n)}
    held = {**noise, "x": np.full(n, rng.normal())}
    base = {k: v for k, v in noise.items() if k != "x"}
    cost = {
        name: len(parquet_bytes(d, exact=["t", "x"])) - len(parquet_bytes(base, exact=["t"]))
        for name, d in (("noise", noise), ("held", held))
    }
    assert cost["noise"] > 7 * n  # random doubles do not compress: ~8 bytes a row
    assert cost["held"] < 0.01 * cost["noise"]


@pytest.mark.parametrize("library", ["pandas", "polars"])
def test_pandas_and_polars_read_the_file_directly(kinematic_run: RunResult, library: str) -> None:
    module = pytest.importorskip(library)  # neither is a dependency of trocar
    frame = module.read_parquet(kinematic_run.run_dir / TIMESERIES)
    ts, _ = read_timeseries(kinematic_run.run_dir)
    assert ts is not None
    assert list(frame.columns) == ["t", "phase", *(c for c in ts.columns if c != "t")]
    assert np.array_equal(np.asarray(frame["e_rcm"], dtype=np.float64), ts["e_rcm"])
    assert [str(p) for p in frame["phase"]] == list(ts.phase)


def test_export_csv_keeps_the_rows_a_sparse_column_was_not_logged_on_empty(tmp_path: Path) -> None:
    from trocar.task.rundir import write_timeseries

    data = synthetic_columns()
    write_timeseries(tmp_path / TIMESERIES, data, exact=["t"], sparse=["sparse"])
    out = tmp_path / "series.csv"
    result = CliRunner().invoke(app, ["export", str(tmp_path), "--csv", "--out", str(out)])
    assert result.exit_code == 0, result.output
    csv, _ = read_timeseries(out)
    parquet, _ = read_timeseries(tmp_path)
    assert csv is not None
    assert parquet is not None
    assert int(np.isnan(csv["sparse"]).sum()) == 360
    for name in parquet.columns:
        assert np.array_equal(csv[name], parquet[name], equal_nan=True), name
