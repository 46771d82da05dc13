"""IBVS on the simulated torque-controlled arm: from joint offsets to the pre-grasp view."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from trocar.kinematics import fk
from trocar.planning.grasp import plan_top_down_grasp
from trocar.sim.loop import run_loop
from trocar.sim.render import Renderer
from trocar.sim.world import World
from trocar.task.motion import arm_controller
from trocar.task.servo import ServoMonitor, VisualServo, projected_features

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@dataclass(frozen=True)
class Served:
    state: str
    time_s: float
    errors: np.ndarray
    final_px: float
    q_error_max: float
    finite: bool


def _corners_W(X_WI: np.ndarray) -> np.ndarray:
    """The four corners of the handle's top face (y_I up on the table) in W."""
    corners = np.array([[sx * 0.05, 0.025, z, 1.0] for sx in (-1, 1) for z in (-0.15, 0.0)])
    return (X_WI @ corners.T).T[:, :3]


@pytest.fixture(scope="module")
def served() -> list[Served]:
    out = []
    with World() as world, Renderer(world.model) as renderer:
        X_WI = world.tracker_pose("instrument_1")
        plan = plan_top_down_grasp(X_WI, like=np.array([0, 0.5, 0, -1.2, 0, 1.0, 0]))
        q_goal = plan.q[0]
        P_W = _corners_W(X_WI)
        for seed in (1, 2):
            offset = np.random.default_rng(seed).normal(0.0, 0.04, 7)
            world.reset(q_goal + offset)
            data = world.data
            assert data is not None
            camera = renderer.camera(data, "stereo_left")
            X_EC = np.linalg.inv(world.scene.X_WB @ fk(world.q)) @ camera.X_WC
            goal_camera = replace(camera, X_WC=world.scene.X_WB @ fk(q_goal) @ X_EC)
            servo = VisualServo(
                world=world,
                renderer=renderer,
                features=projected_features(P_W),
                goal_uv=goal_camera.project(P_W),
                controller=arm_controller(None),
            )
            result = run_loop(world, servo, 3000, monitors=[ServoMonitor(servo)])
            log = result.log
            out.append(
                Served(
                    state=servo.state,
                    time_s=servo.time_s,
                    errors=np.array([f.error_px for f in servo.frames]),
                    final_px=servo.final_error_px,
                    q_error_max=float(np.max(log["q_error_max"])),
                    finite=bool(np.isfinite(log["tau"]).all()),
                )
            )
    return out


def test_the_servo_reaches_two_pixels_from_joint_offsets(served: list[Served]) -> None:
    for run in served:
        assert run.errors[0] > 50.0  # a real offset to remove
        assert run.state == "converged"
        assert run.final_px <= 2.0
        assert run.finite


def test_the_pixel_error_falls_roughly_exponentially(served: list[Served]) -> None:
    for run in served:
        e = run.errors
        # Frame to frame the error shrinks (the camera rate is 30 Hz, the gain 4/s: about 12 %
        # per frame with an exact model); allow the computed-torque lag some slack.
        assert np.all(e[1:] <= e[:-1] * 1.02)
        half = len(e) // 2
        assert e[half] < 0.2 * e[0]
