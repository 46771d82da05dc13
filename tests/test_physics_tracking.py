"""Computed-torque control of the whole RP3b plan in physics (the arm alone, no grasp yet).

With the instrument held rigidly as the scenario's grasp says (applied to the simulated arm's
flange as MuJoCo computes it), the arm's tracking error alone moves the shaft off the trocar
point; this bounds that contribution.
"""

from __future__ import annotations

import numpy as np
import pytest

from trocar.control import ComputedTorqueController
from trocar.planning.pivot_task import plan_pivot_task
from trocar.rcm.metrics import rcm_error
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.robots import scene
from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import ArmDynamicsModel, KinematicReplay, SceneModel, World, track_sampled
from trocar.task.plans import task_limits


@pytest.fixture(scope="module")
def run():  # type: ignore[no-untyped-def]
    scenario = load_scenario(resolve_scenario("rp3b"))
    setup = PortSetup(scenario.port.X_WF, np.asarray(scene.X_WB), scenario.instrument.X_ET)
    plan = plan_pivot_task(
        setup,
        ToolMotion(scenario.path),
        np.asarray(scenario.motion.start_q),
        task_limits(scenario),
        scenario.planner.options(),
    )
    assert plan.success
    sampled = plan.trajectory.sample(1e-3)
    with World(seed=0) as world:
        result = track_sampled(world, ComputedTorqueController(ArmDynamicsModel()), sampled)
    truth = KinematicReplay(SceneModel(), setup.X_ET).replay(result.q)
    return sampled, result, truth


def test_the_whole_plan_is_tracked_without_saturation_or_warnings(run) -> None:  # type: ignore[no-untyped-def]
    _, result, _ = run
    assert result.saturated_ticks == 0
    assert result.mujoco_warnings == 0
    # Half-step lag bound of the PID loop (see test_computed_torque): of order 1e-6 rad here.
    assert result.max_error < 2e-5


def test_tracking_error_alone_keeps_the_shaft_within_micrometres_of_the_port(run) -> None:  # type: ignore[no-untyped-def]
    sampled, result, truth = run
    constrained = sampled.phase != "approach"
    error = rcm_error(np.asarray(scene.X_WF[1])[:3, 3], truth.tip, truth.axis)[constrained]
    # A joint error of e rad moves a point 1 m away by at most about e metres.
    assert error.max() <= 1.0 * result.max_error + 1e-9
    assert error.max() < 2e-5
