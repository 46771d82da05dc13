"""The run report: HTML and figures from a synthetic run directory (complete, failed, partial)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from matplotlib.image import imread

from trocar import TrocarError
from trocar.results.figures import FIGURES
from trocar.results.html_format import as_dict, as_number, sig3
from trocar.results.metrics import RCM_PHASES
from trocar.results.physics_figures import PHYSICS_FIGURES
from trocar.results.plotting import format_length
from trocar.results.report import ReportError, write_report
from trocar.results.series import LEGACY_TIMESERIES, TIMESERIES, read_timeseries
from trocar.results.series_csv import write_csv
from trocar.robots import bh282
from trocar.robots.iiwa14 import TAU_MAX
from trocar.task.rundir import write_timeseries as write_parquet

PHASES = (
    ("approach", 500),
    ("insertion", 300),
    ("pivot", 700),
    ("still", 300),
    ("pivot_reverse", 700),
    ("still", 200),
    ("retraction", 300),
)
FULCRUM = np.array([0.6, 0.0, 0.3])
Q_MAX = np.radians([170, 120, 170, 120, 170, 120, 175])
QD_DATASHEET = np.radians([85, 85, 100, 75, 130, 135, 135])
REASON = "pivot: joint 4 <limit> & q > q_max at s = 0.4"


def _tip_offsets(phases: tuple[tuple[str, int], ...]) -> tuple[list[str], np.ndarray]:
    """Tip positions relative to the fulcrum: down the port axis, then the rp3b line and back."""
    names: list[str] = []
    points: list[np.ndarray] = []
    for name, n in phases:
        s = np.linspace(0.0, 1.0, n)[:, None]
        above, start, end = np.array([0, 0, 0.15]), np.array([0, 0, -0.1]), np.array([0, 0.1, -0.1])
        path = {
            "approach": np.array([-0.3, 0.2, 0.6]) * (1 - s) + above * s,
            "insertion": above * (1 - s) + start * s,
            "pivot": start * (1 - s) + end * s,
            "pivot_reverse": end * (1 - s) + start * s,
            "retraction": start * (1 - s) + above * s,
        }.get(name, np.repeat(points[-1][-1:] if points else above[None], n, axis=0))
        names += [name] * n
        points.append(path)
    return names, np.vstack(points)


def _known_rcm(names: list[str]) -> np.ndarray:
    """Known RCM errors [m]: large on the approach, exactly 0 on insertion and retraction."""
    values = {"approach": 1e-3, "insertion": 0.0, "pivot": 2e-12, "still": 3e-13}
    e = np.array([values.get(name, 1e-12) for name in names])
    e[np.array(names) == "pivot"] *= 1 + np.sin(np.linspace(0, 3, names.count("pivot")))
    return e


def physics_columns(n: int) -> dict[str, np.ndarray]:
    """The physics mode's extra columns: slip, torques, joint error, RCM correction, wall on/off."""
    t = np.arange(n) * 1e-3
    columns = {"slip_m": 2e-5 * t, "slip_rad": 1e-4 * t}
    columns |= {f"tau{i + 1}": 0.3 * TAU_MAX[i] * np.sin(t + i) for i in range(7)}
    columns |= {"q_error_max": np.full(n, 1e-4), "rcm_correction": np.full(n, 1e-6)}
    columns["wall_active"] = (t >= 0.5).astype(np.float64)
    return columns


def write_timeseries(
    run_dir: Path,
    phases: tuple[tuple[str, int], ...] = PHASES,
    *,
    physics: bool = False,
) -> None:
    names, rel = _tip_offsets(phases)
    n = len(names)
    t = np.arange(n) * 1e-3
    axis = -rel / np.linalg.norm(rel, axis=1, keepdims=True)
    axis[rel[:, 2] < 0] *= -1  # inside the body the shaft points from the port to the tip
    axis[rel[:, 2] >= 0] = [0.0, 0.0, -1.0]
    tip = FULCRUM + rel
    q = 0.6 * Q_MAX * np.sin(np.outer(t, np.arange(1, 8)) / 3 + np.arange(7))
    columns: dict[str, np.ndarray] = {"t": t}
    columns |= {f"q{i + 1}": q[:, i] for i in range(7)}
    columns |= {f"qd{i + 1}": np.gradient(q[:, i], t) for i in range(7)}
    for prefix, xyz in (("tip", tip), ("axis", axis), ("fulcrum", np.tile(FULCRUM, (n, 1)))):
        columns |= {f"{prefix}_{c}": xyz[:, k] for k, c in enumerate("xyz")}
    columns |= {f"flange_{c}": (tip - 0.45 * axis)[:, k] for k, c in enumerate("xyz")}
    columns |= {f"tip_ref_{c}": tip[:, k] + 1e-7 for k, c in enumerate("xyz")}
    e = _known_rcm(names)
    columns |= {"tip_error": np.full(n, 1e-7), "e_rcm": e, "e_y": 0.6 * e, "e_z": -0.8 * e}
    columns |= {"e_s": e, "wall_force": 500 * e, "manipulability": 0.1 + 0.02 * np.cos(t)}
    if physics:
        columns |= physics_columns(n)
    data = {"t": t, "phase": np.array(names), **{k: v for k, v in columns.items() if k != "t"}}
    write_parquet(run_dir / TIMESERIES, data, exact=list(columns))


def rewrite(run_dir: Path, change: Callable[[pa.Table], pa.Table]) -> None:
    """Rewrite the run's time series through ``change`` (a pyarrow table to a table)."""
    path = run_dir / TIMESERIES
    pq.write_table(change(pq.read_table(path)), path)


def summary(*, failed: bool = False) -> dict[str, object]:
    stats = {"mean_m": 2.5e-12, "std_m": 1.25e-12, "max_m": 4.0e-12, "n": 1400}
    done = ("approach", "insertion") if failed else tuple(name for name, _ in PHASES)
    phases = [
        {
            "name": name,
            "status": "success",
            "planning_time_s": 0.0012,
            "duration_s": n / 1e3,
            "start_s": 0.0,
            "samples": n,
        }
        for name, n in PHASES
        if name in done
    ]
    if failed:
        phases.append(
            {
                "name": "pivot",
                "status": "failed",
                "planning_time_s": 0.004,
                "duration_s": 0.0,
                "start_s": 0.8,
                "samples": 0,
            }
        )
    return {
        "scenario": "rp3b",
        "mode": "kinematic",
        "status": "failed" if failed else "success",
        "failure": {"phase": "pivot", "reason": REASON} if failed else None,
        "created_utc": "2026-12-15T03:10:00Z",
        "trocar_version": "0.1.0",
        "seed": 0,
        "phases": phases,
        "rcm": {
            "pivoting": stats,
            "still": {"mean_m": 3e-13, "std_m": 0.0, "max_m": 3e-13, "n": 500},
            "all": stats,
            "per_phase": {"pivot": stats},
        },
        "manipulability": {"min": 0.08, "mean": 0.1},
        "tip_error_max_m": 1.7e-7,
        "wall_force_max_n": 2e-9,
        "wall_stiffness_n_per_m": 500.0,
        "limits": {
            "joint_position_min": (-Q_MAX).tolist(),
            "joint_position_max": Q_MAX.tolist(),
            "joint_speed_max": (0.5 * QD_DATASHEET).tolist(),
            "joint_speed_datasheet": QD_DATASHEET.tolist(),
        },
        "planner": {
            "gc": [1, 1, -1],
            "psi_mode": "optimal",
            "objective": 1.234,
            "rcm_check_max_m": 3e-13,
            "samples": 512,
        },
        "paper": {
            "pivoting_mean_m": 2.11e-6,
            "pivoting_std_m": 1.61e-6,
            "pivoting_n": 2309,
            "still_mean_m": 2.9e-7,
            "still_n": 2696,
        },
    }


def make_run(tmp_path: Path, *, failed: bool = False) -> Path:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    write_timeseries(run_dir, PHASES[:2] if failed else PHASES)
    (run_dir / "summary.json").write_text(json.dumps(summary(failed=failed)))
    return run_dir


@pytest.fixture(scope="module")
def complete_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    run_dir = make_run(tmp_path_factory.mktemp("complete"))
    path = write_report(run_dir)
    return run_dir, path.read_text(encoding="utf-8")


def test_the_report_is_written_next_to_the_run_files(complete_run: tuple[Path, str]) -> None:
    run_dir, html = complete_run
    assert (run_dir / "report.html").is_file()
    assert html.startswith("<!DOCTYPE html>")
    assert "rp3b" in html
    assert "kinematic" in html
    assert "2026-12-15T03:10:00Z" in html


def test_the_report_names_every_phase(complete_run: tuple[Path, str]) -> None:
    _, html = complete_run
    for name, _ in PHASES:
        assert f"<td>{name}</td>" in html


def test_rcm_statistics_are_in_micrometres_with_three_significant_digits(
    complete_run: tuple[Path, str],
) -> None:
    _, html = complete_run
    assert "2.50&times;10<sup>-6</sup>" in html  # pivoting mean 2.5e-12 m
    assert "<td>2.11</td>" in html
    assert "<td>1.61</td>" in html
    assert "<td>2309</td>" in html
    assert "<td>1400</td>" in html
    assert "not from commanded values" in html


@pytest.mark.parametrize(
    ("value", "text"),
    [(2.11e-6, "2.11"), (2.1e-6, "2.10"), (2.5e-4, "250"), (1e-9, "0.00100"), (0.0, "0.00")],
)
def test_sig3_keeps_three_significant_digits(value: float, text: str) -> None:
    assert sig3(value, 1e-6) == text


def test_every_figure_is_a_valid_png_linked_from_the_report(complete_run: tuple[Path, str]) -> None:
    run_dir, html = complete_run
    for spec in (spec for spec in FIGURES if spec.listed is None):
        png = run_dir / "figures" / f"{spec.name}.png"
        assert png.stat().st_size > 20_000
        image = imread(png)
        assert image.ndim == 3
        assert image.shape[2] in (3, 4)
        assert min(image.shape[:2]) >= 500  # 150 dpi on figures at least 4 inches high
        assert f'src="figures/{spec.name}.png"' in html


def test_the_time_series_reads_back_with_its_phases(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    ts, notes = read_timeseries(run_dir)
    assert ts is not None
    assert notes == []
    assert len(ts) == sum(n for _, n in PHASES)
    assert [s.name for s in ts.spans()] == [name for name, _ in PHASES]
    assert ts.spans()[1].start_s == pytest.approx(0.5, abs=1e-12)
    assert np.count_nonzero(ts["e_rcm"] == 0) == 300


def test_a_failed_run_shows_its_phase_and_escaped_reason(tmp_path: Path) -> None:
    html = write_report(make_run(tmp_path, failed=True)).read_text(encoding="utf-8")
    assert "Run failed in phase <code>pivot</code>" in html
    assert "joint 4 &lt;limit&gt; &amp; q &gt; q_max at s = 0.4" in html
    assert "<limit>" not in html
    assert html.index("Run failed") < html.index("<h2>Phases</h2>")
    assert (tmp_path / "run" / "figures" / "rcm_distribution.png").is_file()


def test_a_missing_time_series_is_reported_not_raised(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    (run_dir / TIMESERIES).unlink()
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert "time series timeseries.parquet is missing" in html
    assert "<img" not in html


def test_a_damaged_time_series_is_reported_not_raised(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    data = (run_dir / TIMESERIES).read_bytes()
    (run_dir / TIMESERIES).write_bytes(data[: len(data) // 2])
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert "timeseries.parquet is cut short or damaged" in html
    assert "<img" not in html
    assert "<td>approach</td>" in html  # phases from the summary


def test_a_cut_short_legacy_csv_keeps_the_rows_before_the_damage(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    ts, _ = read_timeseries(run_dir)
    assert ts is not None
    legacy = write_csv(ts, run_dir / LEGACY_TIMESERIES)
    (run_dir / TIMESERIES).unlink()
    data = legacy.read_bytes()
    legacy.write_bytes(data[: len(data) // 2])
    (run_dir / "summary.json").unlink()
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert "cut short or damaged" in html
    assert "summary.json is missing" in html
    assert "<td>approach</td>" in html  # phases from the time series
    assert "computed from" in html  # RCM statistics from the rows read


def test_a_missing_run_directory_raises_a_trocar_error_naming_it(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-run"
    with pytest.raises(ReportError, match="no-such-run") as info:
        write_report(missing)
    assert isinstance(info.value, TrocarError)
    assert isinstance(info.value, ValueError)


def test_an_unfinished_run_and_unlogged_columns_are_said_in_the_report(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    data = {**summary(), "status": "running"}
    (run_dir / "summary.json").write_text(json.dumps(data))
    rewrite(run_dir, lambda table: table.drop_columns(["manipulability"]))
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert "Run status running:" in html
    assert "not drawn (columns manipulability not logged)" in html


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (2.11e-6, "2.11 µm"),
        (1.5e-3, "1.5 mm"),
        (3e-13, "300 fm"),
        (0.0, "0 m"),
        (2.0, "2 m"),
        (-4e-9, "-4 nm"),
    ],
)
def test_lengths_are_written_in_a_readable_unit(value: float, text: str) -> None:
    assert format_length(value) == text


# --- physics runs -------------------------------------------------------------------------------

EPSILON = 0.20324575482132984
FINGER_FORCES = [4.423578, 3.618944, 8.008209]


def tactile_cells() -> list[float]:
    """96 cells: two fingertip-corner cells per finger carry its force, one palm cell 0.5 N."""
    cells = np.zeros((4, bh282.N_TACTILE_PER_PAD))
    for k, force in enumerate(FINGER_FORCES):
        cells[k, [21, 23]] = 0.5 * force  # row 7 (the tip), columns 0 and 2
    cells[3, 6 * 2 + 3] = 0.5  # palm row 2, column 3
    return [float(v) for v in cells.ravel()]


OUT_OF_PORT = ("pick", "transport", "approach", "place", "home")
FREE_MOVE = {
    "planner": "rrtconnect",
    "success": True,
    "reason": "",
    "planning_time_s": 0.0201,
    "tries": 1,
    "direct": True,
    "min_clearance_m": 0.05,
    "path_length_rad": 2.5936,
    "straight_length_rad": 2.5936,
    "duration_s": 5.303,
    "recheck_states": 4815,
}


def physics_summary(**grasp: object) -> dict[str, object]:
    """A physics summary: the kinematic one plus the blocks only a physics run writes.

    Its RCM statistics hold every phase, those outside the port at 0.7 m as a real run has them,
    and its two times disagree as the last tick's time and the tick count could.
    """
    data = summary()
    far = {"mean_m": 0.72, "std_m": 0.52, "max_m": 1.32, "n": 4276}
    rcm = as_dict(data["rcm"])
    listed = data["phases"]
    assert isinstance(listed, list)
    rcm["per_phase"] = {name: far for name in OUT_OF_PORT} | {
        name: {"mean_m": 5e-8, "std_m": 7e-8, "max_m": 3e-7, "n": 1000} for name in RCM_PHASES
    }
    phases = [
        {"name": "home", "status": "success", "duration_s": 0.0, "start_s": 0.0, "samples": 0},
        {"name": "pick", "status": "success", "duration_s": 10.2, "start_s": 0.0, "samples": 10167},
    ]
    data.update(
        phases=phases + listed,
        duration_s=50.3,
        simulated_time_s=62.9,
        place={
            "success": True,
            "reason": "",
            "margin_rad": 0.674,
            "release_height_m": 0.002,
            "position_error_m": 0.000966,
            "height_error_m": 2.2e-12,
            "rotation_error_rad": 0.00035,
            "hand_contacts_after_rise": 0,
        },
        home={"hand_contacts": 0, "instrument_moved_m": 8.9e-14},
        free_space={name: FREE_MOVE for name in ("pick", "transport", "place", "home")},
        mode="physics",
        rcm_loop="on",
        mujoco_warnings=0,
        controller_tick_p50_s=2.215e-4,
        controller_tick_p99_s=5.8e-4,
        real_time_factor=2.136,
        real_time_factor_note="simulated over wall time of the task, one process",
        saturated_ticks=0,
        torque_max_fraction=0.249,
        grasp={
            "success": True,
            "reason": "",
            "epsilon": EPSILON,
            "force_closure": True,
            "finger_forces_n": FINGER_FORCES,
            "contacts": 6,
            "slip_max_m": 0.0153,
            "slip_max_rad": 0.192,
            "slip_max_m_in_grasp": 0.00189,
            "mujoco_warnings": 0,
            "tactile_n": tactile_cells(),
        }
        | grasp,
    )
    return data


def make_physics_run(tmp_path: Path, **grasp: object) -> Path:
    run_dir = tmp_path / "physics_run"
    run_dir.mkdir()
    write_timeseries(run_dir, physics=True)
    (run_dir / "summary.json").write_text(json.dumps(physics_summary(**grasp)))
    return run_dir


@pytest.fixture(scope="module")
def physics_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    run_dir = make_physics_run(tmp_path_factory.mktemp("physics"))
    return run_dir, write_report(run_dir).read_text(encoding="utf-8")


def test_a_physics_run_gets_every_figure_as_a_valid_png(physics_run: tuple[Path, str]) -> None:
    run_dir, html = physics_run
    assert {spec.name for spec in PHYSICS_FIGURES} == {"wall_contact", "slip", "torques", "tactile"}
    for spec in FIGURES:
        png = run_dir / "figures" / f"{spec.name}.png"
        image = imread(png)
        assert image.ndim == 3
        assert min(image.shape[:2]) >= 500
        assert f'src="figures/{spec.name}.png"' in html
    assert "not drawn" not in html
    assert f"<b>Figure {len(FIGURES)}. Tactile cells at the grasp.</b>" in html


def test_a_kinematic_run_has_no_physics_figure_or_table(complete_run: tuple[Path, str]) -> None:
    run_dir, html = complete_run
    for spec in PHYSICS_FIGURES:
        assert not (run_dir / "figures" / f"{spec.name}.png").exists()
        assert spec.title not in html
    assert "<h2>Grasp</h2>" not in html
    assert "<h2>Physics simulation</h2>" not in html
    kinematic = [spec for spec in FIGURES if spec.listed is None]
    assert f"<b>Figure {len(kinematic)}. " in html
    assert f"<b>Figure {len(kinematic) + 1}. " not in html


def test_the_grasp_table_shows_epsilon_forces_and_slip(physics_run: tuple[Path, str]) -> None:
    _, html = physics_run
    grasp = html[html.index("<h2>Grasp</h2>") : html.index("<h2>Physics simulation</h2>")]
    assert "<td>Ferrari-Canny epsilon (l1, after closing)</td><td>0.203</td>" in grasp
    assert str(EPSILON) not in html
    assert "<td>force closure</td><td>yes</td>" in grasp
    assert "<td>4.42, 3.62, 8.01 N</td>" in grasp
    assert "<td>slip max (whole run)</td><td>15.3 mm</td>" in grasp
    assert "<td>192 mrad</td>" in grasp
    assert '<span class="success">success</span>' in grasp


def test_the_physics_keys_are_tabled(physics_run: tuple[Path, str]) -> None:
    _, html = physics_run
    assert "<td>RCM tracking loop</td><td>on</td>" in html
    assert "<td>MuJoCo warnings (whole run)</td><td>0</td>" in html
    assert "<td>controller tick compute time p50</td><td>222 µs</td>" in html
    assert "<td>controller tick compute time p99</td><td>580 µs</td>" in html
    assert "<td>real-time factor (simulated / wall time)</td><td>2.14</td>" in html


def test_the_physics_captions_say_what_is_plotted(physics_run: tuple[Path, str]) -> None:
    _, html = physics_run
    assert "measured in the simulation" in html
    assert "slip position" not in html  # legends stay in the PNG
    assert "maximum 0.06 mm at t = 3.00 s" in html  # slip_m = 2e-5 t, t up to 2.999 s
    assert "96 in all." in html
    assert "finger 3 8.01 N, palm 0.50 N" in html
    assert "320, 320, 176, 176, 110, 40, 40 N m" in html


def test_the_tactile_heat_map_decodes_and_shows_the_loaded_cells(
    physics_run: tuple[Path, str],
) -> None:
    run_dir, _ = physics_run
    image = imread(run_dir / "figures" / "tactile.png")[..., :3]
    assert image.shape[0] >= 500
    assert image.shape[1] > 2 * image.shape[0]  # four pads side by side
    # YlOrRd: the most loaded cells are dark red (high red, low green and blue).
    dark_red = (image[..., 0] > 0.4) & (image[..., 1] < 0.15) & (image[..., 2] < 0.2)
    assert np.count_nonzero(dark_red) > 500


def test_tactile_cells_of_the_wrong_length_leave_out_the_heat_map(tmp_path: Path) -> None:
    run_dir = make_physics_run(tmp_path, tactile_n=[0.0] * 120)
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert not (run_dir / "figures" / "tactile.png").exists()
    assert "Tactile cells at the grasp" not in html
    assert (run_dir / "figures" / "slip.png").is_file()


def test_a_failed_grasp_with_no_rows_still_gets_the_heat_map(tmp_path: Path) -> None:
    run_dir = make_physics_run(tmp_path, success=False, reason="no force closure: epsilon 0")
    rewrite(run_dir, lambda table: table.slice(0, 0))
    html = write_report(run_dir).read_text(encoding="utf-8")
    assert imread(run_dir / "figures" / "tactile.png").ndim == 3
    assert "<td>reason</td><td>no force closure: epsilon 0</td>" in html
    assert '<span class="failed">failed</span>' in html
    assert "Slip of the instrument in the hand: not drawn (no rows logged)" in html


# --- what the report says and how --------------------------------------------------------------


def _section(html: str, title: str) -> str:
    """The HTML from the heading ``title`` to the next heading."""
    start = html.index(f"<h2>{title}</h2>")
    return html[start : html.index("<h2>", start + 4)]


def test_the_report_cites_the_paper_not_a_file_outside_the_repository(
    complete_run: tuple[Path, str], physics_run: tuple[Path, str]
) -> None:
    for _, html in (complete_run, physics_run):
        assert "REFERENCE" not in html
        assert "issue" not in html
        assert "Virtual Reality Simulation of a Robotic Laparoscopic Surgical System" in html
        assert "Section IV" in html


def test_rcm_rows_are_only_for_the_phases_with_the_tip_in_the_port(
    physics_run: tuple[Path, str],
) -> None:
    _, html = physics_run
    rcm = _section(html, "RCM error")
    for name in RCM_PHASES:
        assert f"<td>phase {name}</td>" in rcm
    for name in OUT_OF_PORT:
        assert f"<td>phase {name}</td>" not in rcm
    assert "7.20&times;10<sup>5</sup>" not in html  # 0.72 m in µm
    assert "all but approach" not in html
    assert "<td>all phases with the tip in the port (insertion, pivot, still, " in rcm


def test_rcm_rows_from_the_time_series_are_only_for_the_port_phases(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path)
    (run_dir / "summary.json").write_text(json.dumps({**summary(), "rcm": None}))
    rcm = _section(write_report(run_dir).read_text(encoding="utf-8"), "RCM error")
    assert "computed from timeseries.parquet" in rcm
    assert "<td>phase pivot</td>" in rcm
    assert "<td>phase approach</td>" not in rcm


def test_the_place_and_home_tables_have_readable_names_with_their_units(
    physics_run: tuple[Path, str],
) -> None:
    _, html = physics_run
    place = _section(html, "Place")
    assert "<td>position error (distance from where it was picked)</td><td>0.966 mm</td>" in place
    assert "<td>height error (signed, up positive)</td><td>2.2 pm</td>" in place
    assert "<td>rotation error</td><td>0.350 mrad</td>" in place
    assert "<td>release height above the resting pose</td><td>2.00 mm</td>" in place
    assert "<td>hand contacts with the instrument after the hand rose</td><td>0</td>" in place
    home = _section(html, "Home")
    assert "<td>hand contacts with the instrument at home</td><td>0</td>" in home
    assert "<td>motion of the put-down instrument during the move home</td><td>89 fm</td>" in home
    for key in ("position_error_m", "height_error_m", "margin_rad", "instrument_moved_m"):
        assert key not in html


def test_the_free_space_table_has_one_row_per_move(physics_run: tuple[Path, str]) -> None:
    _, html = physics_run
    moves = _section(html, "Free-space moves")
    assert moves.count("<tr>") == 1 + 4
    assert "<th>planning [ms]</th>" in moves
    assert "<th>smallest clearance [mm]</th>" in moves
    row = (
        "<td>pick: home to the pregrasp</td><td>rrtconnect</td>"
        '<td><span class="success">success</span></td><td>20.1</td><td>1</td><td>yes</td>'
        "<td>&ge; 50.0</td><td>2.59</td><td>2.59</td><td>5.30</td>"
    )
    assert row in moves
    assert "nothing within that distance" in moves


def test_the_report_shows_one_defined_simulated_time(
    complete_run: tuple[Path, str], physics_run: tuple[Path, str]
) -> None:
    _, physics = physics_run
    assert physics.count("<td>simulated") == 1
    label = "simulated time (of the logged ticks, from the first move of the pick to the end of "
    label += "the run)"
    assert f"<td>{label}</td><td>62.90 s</td>" in physics
    assert "50.30" not in physics
    _, kinematic = complete_run
    assert kinematic.count("<td>simulated") == 1
    assert "from the first move of the approach to the end of the run)</td><td>3.00 s" in kinematic


def test_summary_numbers_are_read_strictly() -> None:
    assert as_number(True) is None
    assert as_number("1.0") is None
    assert as_number(3) == 3.0
