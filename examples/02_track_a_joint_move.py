"""Track a joint move: a collision-free path to above an instrument, tracked by computed torque.

The free-space planner (OMPL RRTConnect, shortcutting, time-optimal parameterisation, a dense
re-check) plans from the start pose to the pregrasp of ``instrument_2`` against a MuJoCo
collision checker of the scene; the timed path is sampled at 1 kHz and tracked on the physics
world by the computed-torque controller.

Run: ``python examples/02_track_a_joint_move.py``
"""

from __future__ import annotations

import numpy as np

from trocar.control.computed_torque import ComputedTorqueController
from trocar.planning.freespace import FreeSpaceOptions, plan_free
from trocar.planning.grasp import plan_top_down_grasp
from trocar.planning.trajectory import Trajectory, free_move
from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import ArmDynamicsModel, CollisionChecker, World
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.loop import run_loop


def main() -> None:
    """Plan, track and report the tracking error and the planner's figures."""
    q0 = np.asarray(load_scenario(resolve_scenario("rp3b")).motion.start_q, dtype=np.float64)
    with World() as world:
        world.reset(q0)
        grasp = plan_top_down_grasp(world.body_pose("instrument_2"), like=q0)
        plan = plan_free(q0, grasp.q[0], CollisionChecker(), options=FreeSpaceOptions(seed=1))
        if not plan.success or plan.trajectory is None:
            raise SystemExit(f"no plan: {plan.reason}")
        print(
            f"planned in {1e3 * plan.planning_time_s:.1f} ms ({plan.tries} try, direct: "
            f"{plan.direct}); {plan.path_length_rad:.3f} rad long, clearance at least "
            f"{1e3 * plan.min_clearance_m:.1f} mm over {plan.checks} re-checked states"
        )
        sampled = Trajectory([free_move("move", plan.trajectory)]).sample(1e-3)
        reference = JointReference.from_sampled(sampled, hand=np.zeros(4))
        tracker = JointTracker(reference, ComputedTorqueController(ArmDynamicsModel()))
        log = run_loop(world, tracker, reference.n).log
    error = np.abs(log["q_ref"] - log["q"]).max()
    print(f"tracked {reference.n} ticks: largest joint error {error:.2e} rad")
    print(f"saturated ticks: {log.saturated_ticks}, MuJoCo warnings: {log.warnings}")


if __name__ == "__main__":
    main()
