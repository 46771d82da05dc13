"""The pick on vision in physics: it grasps and lifts; each perception failure ends it cleanly."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from trocar.scenario import load_scenario
from trocar.scenario.catalog import resolve_scenario
from trocar.task.context import PhysicsContext
from trocar.task.phase import outcome
from trocar.task.phases import StartAtHome, VisionPick
from trocar.task.physics import run_physics
from trocar.task.record import PhaseOutcome, RunRecord
from trocar.task.run import true_fulcrum
from trocar.task.writer import write_run

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@dataclass(frozen=True)
class Hide:
    """A test phase that moves the picked instrument where the cameras cannot see it (the floor)."""

    name: str = "hide"
    rows: tuple[str, ...] = ("hide",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        world = ctx.world
        X = np.eye(4)
        X[:3, 3] = [1.5, 1.5, 0.03]
        world.place_instrument(world.scene.instrument_name, X)
        return outcome(self.name)


@dataclass(frozen=True)
class Uncode:
    """A test phase that paints the picked instrument's code band the body's blue."""

    name: str = "uncode"
    rows: tuple[str, ...] = ("uncode",)

    def run(self, ctx: PhysicsContext) -> PhaseOutcome:
        model = ctx.world.model
        body = model.body(ctx.world.scene.instrument_name).id
        handle = next(g for g in range(model.ngeom) if model.geom_bodyid[g] == body)
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == body:
                model.geom_rgba[g] = model.geom_rgba[handle]
                model.geom_matid[g] = model.geom_matid[handle]
        return outcome(self.name)


def _run(*phases: object) -> RunRecord:
    from trocar.sim import SceneModel

    scenario = load_scenario(resolve_scenario("rp3b"))
    return run_physics(
        scenario,
        phases=phases,  # type: ignore[arg-type]
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )


@pytest.fixture(scope="module")
def picked() -> RunRecord:
    return _run(StartAtHome(), VisionPick())


def test_the_vision_pick_grasps_and_lifts(picked: RunRecord) -> None:
    assert picked.status == "success", picked.failure
    grasp = picked.facts["grasp"]
    assert grasp["success"]
    assert grasp["lifted_height_m"] > 0.05
    assert np.isfinite(np.asarray(picked.log["tau"])).all()


def test_the_servo_converges_and_the_estimates_are_close(picked: RunRecord) -> None:
    p = picked.facts["perception"]
    ibvs = p["ibvs"]
    assert ibvs["converged"]
    assert ibvs["final_error_px"] <= 2.0
    assert len(ibvs["t_s"]) == ibvs["frames"] == len(ibvs["error_px"])
    for view in ("scan", "pregrasp"):
        errors = p[view]["errors"]
        assert errors["position_m"] < 3e-3
        assert errors["axis_rad"] < np.deg2rad(2.0)
    assert p["grasp_offset"]["position_m"] < 3e-3
    # The scan, the servo's frames and the full-size pair of the pre-grasp view.
    assert p["frames_used"] == 2 + ibvs["frames"]


def test_the_run_directory_shows_the_perception(picked: RunRecord, tmp_path: Path) -> None:
    summary = write_run(tmp_path, picked, {"scenario": "rp3b", "mode": "physics"})
    assert summary["perception"]["instrument"] == "instrument_1"
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["perception"]["ibvs"]["converged"]
    html = (tmp_path / "report.html").read_text()
    assert "Perception" in html
    for name in ("perception_scan", "perception_servo", "ibvs_error"):
        assert (tmp_path / "figures" / f"{name}.png").is_file()
        assert f"figures/{name}.png" in html


@pytest.mark.parametrize(
    ("phases", "reason"),
    [
        ((StartAtHome(), Hide(), VisionPick()), "not_detected"),
        ((StartAtHome(), Uncode(), VisionPick()), "not_identified"),
        ((StartAtHome(), VisionPick(servo_timeout_s=0.2)), "servo_not_converged"),
    ],
)
def test_each_perception_failure_ends_the_pick_with_its_reason(
    phases: tuple[object, ...], reason: str, tmp_path: Path
) -> None:
    record = _run(*phases)
    assert record.status == "failed"
    assert record.failure is not None
    assert record.failure.phase == "pick"
    assert record.failure.reason.startswith(reason)
    assert np.isfinite(np.asarray(record.log["tau"])).all()
    assert np.isfinite(np.asarray(record.log["q_ref"])).all()
    summary = write_run(tmp_path, record, {"scenario": "rp3b", "mode": "physics"})
    assert summary["status"] == "failed"
    assert summary["perception"]["failure"] == reason
    assert (tmp_path / "report.html").is_file()


def test_the_port_registered_by_stereo_is_near_the_true_fulcrum() -> None:
    from dataclasses import replace

    from trocar.sim import SceneModel
    from trocar.task.phases import RegisterPort

    base = load_scenario(resolve_scenario("rp3b"))
    scenario = replace(base, port=replace(base.port, source="vision"))
    record = run_physics(
        scenario,
        phases=(StartAtHome(), RegisterPort()),
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )
    assert record.status == "success", record.failure
    block = record.facts["port_registration"]
    assert block["port"] == scenario.port.name
    assert block["errors"]["position_m"] < 5e-3
    assert block["errors"]["axis_rad"] < np.deg2rad(5.0)
