"""A short physics run written as a real run directory, shared by the replay tests.

The arm moves smoothly away from its start while the hand closes, for 0.6 s of simulated time in
two phases; a monitor keeps the true world pose of every geom at every tick (the state the
sample of that tick was sensed in), for comparison with what the log reconstructs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from trocar.control import ComputedTorqueController
from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import SceneModel
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import Command, Monitor, run_loop
from trocar.sim.sample import WorldSample
from trocar.sim.world import World
from trocar.task.record import PhaseOutcome, RunRecord
from trocar.task.run import true_fulcrum
from trocar.task.writer import write_run

Q0 = np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0])
TICKS = 600


class GeomTruth:
    """Keeps the world's geom positions and rotations at every tick."""

    name = "geom_truth"

    def __init__(self, world: World) -> None:
        self.world = world
        self.xpos: list[np.ndarray] = []
        self.xmat: list[np.ndarray] = []

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        data = self.world.data
        assert data is not None
        self.xpos.append(np.array(data.geom_xpos))
        self.xmat.append(np.array(data.geom_xmat))
        return None


def reference() -> JointReference:
    s = np.linspace(0.0, 1.0, TICKS)
    blend = 3 * s**2 - 2 * s**3
    dq = np.array([0.5, -0.2, 0.3, 0.4, -0.3, 0.2, 0.6])
    q = Q0 + blend[:, None] * dq
    qd = np.gradient(q, 1e-3, axis=0)
    close = 0.8 * s
    return JointReference(
        phase=np.where(s < 0.5, "home", "pivot").astype(np.str_),
        q=q,
        qd=qd,
        qdd=np.gradient(qd, 1e-3, axis=0),
        hand=np.column_stack([np.zeros(TICKS), close, close, close]),
        tip_ref=np.full((TICKS, 3), np.nan),
        gc=np.zeros((TICKS, 3)),
        constrained=np.zeros(TICKS, dtype=bool),
    )


def short_run(run_dir: Path, monitors: Sequence[Monitor] = ()) -> GeomTruth:
    """Run the motion on a physics world and write ``run_dir`` (see the module docstring).

    ``monitors`` watch every tick after the one that keeps the geoms' poses.
    """
    scenario = load_scenario(resolve_scenario("rp3b"))
    world = World()
    world.reset(Q0)
    truth = GeomTruth(world)
    tracker = JointTracker(reference(), ComputedTorqueController(ArmDynamicsModel()))
    result = run_loop(world, tracker, TICKS, monitors=[truth, *monitors])
    log = result.log
    phase = PhaseOutcome(name="pivot", status="success", reason="", samples=log.n, log=log)
    record = RunRecord(
        scenario=scenario,
        mode="physics",
        status="success",
        failure=None,
        phases=(phase,),
        log=log,
        fulcrum=true_fulcrum(SceneModel(), scenario),
        wall_time_s=log.wall_s,
    )
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "scenario.toml").write_text(scenario.to_toml())
    summary = {"scenario": scenario.name, "mode": "physics", "seed": scenario.seed}
    write_run(run_dir, record, summary)
    return truth


@pytest.fixture(scope="session")
def replay_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, GeomTruth]:
    """The short run's directory and the true geom poses of its ticks (one per test session)."""
    run_dir = tmp_path_factory.mktemp("replay") / "run"
    return run_dir, short_run(run_dir)
