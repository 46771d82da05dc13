"""``[faults.camera_dropout]``: the vision pick gets no image in the window and says so."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from trocar.kinematics import fk
from trocar.planning.grasp import plan_top_down_grasp
from trocar.scenario import load_scenario, scenario_from_text
from trocar.scenario.catalog import resolve_scenario
from trocar.scenario.faults import WindowFault
from trocar.sim.loop import run_loop
from trocar.sim.render import Renderer
from trocar.sim.world import CONTROL_PERIOD, World
from trocar.task.camera_fault import CAMERA_WAIT_S, CameraOutage, camera_outage
from trocar.task.motion import arm_controller
from trocar.task.servo import ServoMonitor, VisualServo, projected_features

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _dropout(extra: str = "") -> str:
    return f'name = "x"\n[faults.camera_dropout]\ntime_s = 0.5\nduration_s = 1.25\n{extra}'


def test_the_window_counts_from_the_pick_by_default() -> None:
    s = scenario_from_text(_dropout())
    spec = s.faults.camera_dropout
    assert spec is not None
    assert spec.phase == "pick"
    assert scenario_from_text(s.to_toml()) == s
    outage = camera_outage(s, 3.0)
    assert outage is not None
    assert (outage.start_s, outage.end_s) == (3.5, 4.75)
    assert outage.sees(3.49)
    assert not outage.sees(3.5)
    assert not outage.sees(4.7)
    assert outage.sees(4.75)
    home = camera_outage(scenario_from_text(_dropout('phase = "home"\n')), 3.0)
    assert home is not None
    assert (home.start_s, home.end_s) == (0.5, 1.75)
    # A phase after the pick: the cameras are no longer used.
    assert camera_outage(scenario_from_text(_dropout('phase = "pivot"\n')), 3.0) is None
    assert camera_outage(scenario_from_text('name = "x"\n'), 3.0) is None


def test_the_servo_holds_still_without_images_and_converges_after() -> None:
    with World() as world, Renderer(world.model, 320, 180) as renderer:
        X_WI = world.tracker_pose("instrument_1")
        plan = plan_top_down_grasp(X_WI, like=np.array([0, 0.5, 0, -1.2, 0, 1.0, 0]))
        q_goal = plan.q[0]
        corners = np.array([[sx * 0.05, 0.025, z, 1.0] for sx in (-1, 1) for z in (-0.15, 0.0)])
        P_W = (X_WI @ corners.T).T[:, :3]
        world.reset(q_goal + np.random.default_rng(1).normal(0.0, 0.04, 7))
        data = world.data
        assert data is not None
        t0 = float(data.time)
        camera = renderer.camera(data, "stereo_left")
        X_EC = np.linalg.inv(world.scene.X_WB @ fk(world.q)) @ camera.X_WC
        goal_camera = replace(camera, X_WC=world.scene.X_WB @ fk(q_goal) @ X_EC)
        outage = CameraOutage(t0 + 0.2, t0 + 0.7)
        servo = VisualServo(
            world=world,
            renderer=renderer,
            features=projected_features(P_W),
            goal_uv=goal_camera.project(P_W),
            controller=arm_controller(None),
            sees=outage.sees,
        )
        log = run_loop(world, servo, 4000, monitors=[ServoMonitor(servo)]).log
    assert servo.state == "converged"
    times = np.array([f.t for f in servo.frames])
    assert not np.any((times >= outage.start_s) & (times < outage.end_s))
    # One frame every period_ticks ticks: the window of 0.5 s holds 15 of them (+-1).
    expected = 0.5 / (servo.period_ticks * CONTROL_PERIOD)
    assert abs(servo.dropped - expected) <= 1.0
    # Without an image the reference stops: q_ref is constant through the window.
    t = np.asarray(log["t"])
    inside = (t > outage.start_s + servo.period_ticks * CONTROL_PERIOD) & (t < outage.end_s)
    q_ref = np.asarray(log["q_ref"])[inside]
    assert inside.sum() > 300
    assert np.abs(q_ref - q_ref[0]).max() < 1e-12
    # Before the window the arm was servoing (the reference moved).
    before = (t > t0) & (t < outage.start_s)
    assert np.abs(np.diff(np.asarray(log["q_ref"])[before], axis=0)).max() > 1e-6


def test_a_dropout_longer_than_the_wait_ends_the_pick(tmp_path: Path) -> None:
    from trocar.sim import SceneModel
    from trocar.task.phases import StartAtHome, VisionPick
    from trocar.task.physics import run_physics
    from trocar.task.run import true_fulcrum
    from trocar.task.writer import write_run

    base = load_scenario(resolve_scenario("rp3b"))
    fault = WindowFault(time_s=0.0, duration_s=60.0, phase="pick", key="faults.camera_dropout")
    scenario = replace(base, faults=replace(base.faults, camera_dropout=fault))
    record = run_physics(
        scenario,
        phases=(StartAtHome(), VisionPick()),
        fulcrum=true_fulcrum(SceneModel(), scenario),
    )
    assert record.status == "failed"
    assert record.failure is not None
    assert record.failure.phase == "pick"
    assert record.failure.reason.startswith("camera_dropout")
    perception = record.facts["perception"]
    assert perception["frames_used"] == 0
    assert perception["camera_dropout"]["waited_s"] == pytest.approx(CAMERA_WAIT_S, abs=2e-3)
    assert np.isfinite(np.asarray(record.log["tau"])).all()
    assert np.isfinite(np.asarray(record.log["q_ref"])).all()
    summary = write_run(tmp_path, record, {"scenario": "rp3b", "mode": "physics"})
    assert summary["perception"]["failure"] == "camera_dropout"
