"""Step the world: the arm held at its start pose by a controller of your own, for one second.

A controller is any object with ``command(k, sample) -> Command``; the tick loop senses the world,
asks the controller and steps the world at the 1 ms control period. Here the controller cancels
gravity with the controller's own dynamics model and adds a PD term on the joints.

Run: ``python examples/01_step_the_world.py``
"""

from __future__ import annotations

import numpy as np

from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import ArmDynamicsModel, World
from trocar.sim.loop import Command, run_loop
from trocar.sim.sample import WorldSample


class HoldStill:
    """Gravity compensation plus joint PD toward a fixed configuration."""

    def __init__(self, q: np.ndarray) -> None:
        """Hold ``q`` (7,) [rad]."""
        self.q = q
        self.model = ArmDynamicsModel()

    def command(self, k: int, sample: WorldSample) -> Command:
        """``tau = bias(q, qd) + Kp (q* - q) - Kd qd`` for tick ``k``."""
        self.model.set_hand_qpos(sample.hand_qpos)
        bias = self.model.bias(sample.q, sample.qd)
        tau = bias + 400.0 * (self.q - sample.q) - 40.0 * sample.qd
        return Command(
            tau=tau,
            hand=np.zeros(4),
            phase="hold",
            q_ref=self.q,
            tip_ref=np.full(3, np.nan),
            q_error_max=float(np.abs(self.q - sample.q).max()),
        )


def main() -> None:
    """Hold the start pose for 1 s and print what the world sensed."""
    q0 = np.asarray(load_scenario(resolve_scenario("rp3b")).motion.start_q, dtype=np.float64)
    with World() as world:
        world.reset(q0)
        log = run_loop(world, HoldStill(q0), 1000).log
        last = world.sense()
    print(f"ticks: {log.n}, simulated {log['t'][-1]:.3f} s in {log.wall_s:.2f} s of wall time")
    print(f"largest joint error: {np.abs(log['q'] - q0).max():.2e} rad")
    print(f"flange at {np.round(last.flange, 4)} m, instrument_1 tip at {np.round(last.tip, 4)} m")
    print(f"MuJoCo warnings: {log.warnings}")


if __name__ == "__main__":
    main()
