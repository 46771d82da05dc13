"""The task's phases one at a time, their runner, and the tick loop's monitors.

Failures are injected through the run's options (a grasp planned beside the handle, a monitor that
trips) or by a fake phase, never by patching a module.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from trocar.control.computed_torque import ComputedTorqueController
from trocar.planning.freespace import FreeSpaceOptions
from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import ArmDynamicsModel, SceneModel, World
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.loop import Command, empty_log, run_loop
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.context import INSTRUMENT, PhysicsContext, PhysicsOptions
from trocar.task.phase import outcome, run_phases
from trocar.task.phases import Pick, Place, StartAtHome
from trocar.task.physics import run_physics
from trocar.task.record import PhaseOutcome
from trocar.task.run import true_fulcrum
from trocar.task.writer import write_run

SCENARIO = load_scenario(resolve_scenario("rp3b"))
FULCRUM = true_fulcrum(SceneModel(), SCENARIO)


@dataclass
class Fake:
    """A phase that ends as it is told and counts its runs."""

    name: str
    status: str = "success"
    rows: tuple[str, ...] = ()
    runs: int = 0

    def __post_init__(self) -> None:
        self.rows = self.rows or (self.name,)

    def run(self, ctx: list[str]) -> PhaseOutcome:
        self.runs += 1
        ctx.append(self.name)
        if self.status == "raise":
            raise RuntimeError("boom")
        return PhaseOutcome(name=self.name, status=self.status, reason=f"{self.name} said so")  # type: ignore[arg-type]


class TripAt:
    """A monitor that stops the loop at the first tick at or after ``t`` [s] in ``phase``."""

    name = "trip"

    def __init__(self, t: float, phase: str | None = None) -> None:
        self.t, self.phase = t, phase

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        if sample.t >= self.t - 1e-12 and (
            self.phase is None or (previous and previous.phase == self.phase)
        ):
            return f"t = {sample.t:.3f} s"
        return None


def hold_reference(q: np.ndarray, n: int) -> JointReference:
    zero = np.zeros((n, 7))
    return JointReference(
        phase=np.array(["hold"] * n),
        q=np.tile(q, (n, 1)),
        qd=zero,
        qdd=zero,
        hand=np.zeros((n, 4)),
        tip_ref=np.full((n, 3), np.nan),
        gc=np.zeros((n, 3)),
        constrained=np.zeros(n, dtype=np.bool_),
    )


def test_the_runner_stops_at_the_first_failure_and_skips_the_rest_row_by_row() -> None:
    phases = [Fake("a"), Fake("b", "failed"), Fake("c", rows=("c1", "c2")), Fake("d")]
    seen: list[str] = []
    result = run_phases(phases, seen)
    assert seen == ["a", "b"]
    assert [o.status for o in result.outcomes] == ["success", "failed", "skipped", "skipped"]
    assert result.failed is result.outcomes[1]
    rows = [row for o in result.outcomes for row in o.rows()]
    assert [(r["name"], r["status"]) for r in rows] == [
        ("a", "success"),
        ("b", "failed"),
        ("c1", "skipped"),
        ("c2", "skipped"),
        ("d", "skipped"),
    ]
    assert rows[2]["reason"] == "not run: b failed: b said so"
    assert phases[3].runs == 0
    assert result.log.n == 0


def test_an_error_in_a_phase_passes_through_with_the_phase_name() -> None:
    with pytest.raises(RuntimeError, match="boom") as error:
        run_phases([Fake("a"), Fake("b", "raise"), Fake("c")], [])
    assert error.value.phase == "b"  # type: ignore[attr-defined]


def test_a_monitor_stops_the_loop_at_its_tick_before_the_command() -> None:
    with World() as world:
        q = np.asarray(SCENARIO.motion.start_q)
        world.reset(q)
        tracker = JointTracker(hold_reference(q, 100), ComputedTorqueController(ArmDynamicsModel()))
        result = run_loop(world, tracker, 100, monitors=[TripAt(0.025)])
        assert result.stop is not None
        assert result.stop.monitor == "trip"
        assert result.stop.tick == 25
        assert result.log.n == 25
        # The tripping tick's command was not applied: the world stopped at its sample.
        assert result.stop.sample.t == pytest.approx(25 * CONTROL_PERIOD)
        assert world.time == pytest.approx(25 * CONTROL_PERIOD)
        np.testing.assert_allclose(np.diff(result.log["t"]), CONTROL_PERIOD, atol=1e-12)
        # Holding the start pose, the arm does not move by more than its tracking error.
        assert np.abs(result.log["q"] - q).max() < 1e-4


def test_any_object_with_a_command_method_drives_the_world() -> None:
    class Limp:
        """Zero torque: the arm falls under gravity."""

        def command(self, k: int, sample: WorldSample) -> Command:
            return Command(
                tau=np.zeros(7),
                hand=np.zeros(4),
                phase="limp",
                q_ref=sample.q,
                tip_ref=np.full(3, np.nan),
                q_error_max=0.0,
            )

    with World() as world:
        q = np.asarray(SCENARIO.motion.start_q)
        world.reset(q)
        log = run_loop(world, Limp(), 200).log
        assert set(log["phase"].tolist()) == {"limp"}
        assert np.abs(log["q"][-1] - q).max() > 1e-3  # it fell
        assert np.all(log["tau"] == 0.0)


def test_the_sample_reads_the_instrument_sites_and_no_slip_without_a_grasp() -> None:
    with World() as world:
        world.reset(np.asarray(SCENARIO.motion.start_q))
        sample = world.sense()
        d, sc = world.data, world.scene
        assert d is not None
        np.testing.assert_array_equal(sample.tip, d.site_xpos[sc.tip_site])
        np.testing.assert_allclose(np.linalg.norm(sample.axis), 1.0, atol=1e-12)
        np.testing.assert_allclose(sample.X_WI, world.body_pose(INSTRUMENT), atol=1e-12)
        assert np.isnan(sample.slip_m)
        assert sample.wall_force == 0.0
        assert not sample.wall_active
        # The instruments rest on the table: the hand's touch cells read nothing.
        assert sample.tactile.shape == (96,)
        assert np.all(sample.tactile == 0.0)


@pytest.fixture(scope="module")
def picked() -> tuple[PhysicsContext, PhaseOutcome]:
    world = World(instrument_name=INSTRUMENT)
    ctx = PhysicsContext(
        scenario=SCENARIO,
        options=PhysicsOptions(),
        world=world,
        X_WI_rest=world.body_pose(INSTRUMENT),
    )
    StartAtHome().run(ctx)
    return ctx, Pick().run(ctx)


def test_the_pick_alone_grasps_and_lifts_the_instrument(picked) -> None:  # type: ignore[no-untyped-def]
    ctx, result = picked
    assert result.ok, result.reason
    assert ctx.grasp is not None
    assert ctx.grasp.force_closure
    assert ctx.X_EI is not None
    assert result.samples == result.log.n > 0
    assert set(result.log["phase"].tolist()) == {"pick"}
    assert result.facts["grasp"]["success"]
    # Lifted 0.1 m from where the fingers closed on it (they raise it 2.6 mm off the table as
    # they close, measured).
    assert ctx.grasp.lifted_height_m == pytest.approx(0.1, abs=1e-3)
    lift = ctx.world.body_pose(INSTRUMENT)[2, 3] - ctx.X_WI_rest[2, 3]
    assert 0.1 < lift < 0.105


def test_the_place_alone_puts_the_picked_instrument_back(picked) -> None:  # type: ignore[no-untyped-def]
    ctx, _ = picked
    result = Place().run(ctx)
    assert result.ok, result.reason
    place = result.facts["place"]
    assert place["position_error_m"] < 2e-3
    assert place["hand_contacts_after_rise"] == 0
    # Slip is sensed while the hand holds the instrument, and no longer once it opens.
    slip = result.log["slip_m"]
    assert np.isfinite(slip[0])
    assert np.isnan(slip[-1])


def test_a_grasp_planned_beside_the_handle_fails_the_pick() -> None:
    with World(instrument_name=INSTRUMENT) as world:
        ctx = PhysicsContext(
            scenario=SCENARIO,
            options=PhysicsOptions(grasp_pose_error=(0.0, 0.15, 0.0), perception="ground-truth"),
            world=world,
            X_WI_rest=world.body_pose(INSTRUMENT),
        )
        StartAtHome().run(ctx)
        result = Pick().run(ctx)
    assert result.status == "failed"
    assert "no contact" in result.reason
    assert not result.facts["grasp"]["success"]


def test_a_pick_without_a_free_path_to_the_pregrasp_fails_and_says_why() -> None:
    # 0.2 m of clearance: the arm's own links are closer than that at home (65 mm, link 2 to
    # link 4), so the start of the move is invalid.
    options = PhysicsOptions(free_space=FreeSpaceOptions(clearance=0.2))
    with World(instrument_name=INSTRUMENT) as world:
        ctx = PhysicsContext(
            scenario=SCENARIO, options=options, world=world, X_WI_rest=world.body_pose(INSTRUMENT)
        )
        StartAtHome().run(ctx)
        result = Pick().run(ctx)
    assert result.status == "failed"
    assert result.reason.startswith("no path to the pregrasp: start invalid")
    assert "mm" in result.reason  # it names the closest pair and its distance
    assert result.log.n == 0
    move = result.facts["free_space"]["pick"]
    assert not move["success"]
    assert move["duration_s"] is None


def test_a_monitor_of_the_options_aborts_the_run_with_a_complete_directory(tmp_path: Path) -> None:
    options = PhysicsOptions(monitors=(TripAt(0.0, phase="transport"),))
    record = run_physics(SCENARIO, options=options, fulcrum=FULCRUM)
    assert record.status == "aborted"
    assert record.failure is not None
    assert record.failure.phase == "transport"
    assert record.failure.reason.startswith("trip at t = ")
    statuses = {row["name"]: row["status"] for o in record.phases for row in o.rows()}
    assert statuses["pick"] == "success"
    assert statuses["transport"] == "aborted"
    assert statuses["pivot"] == statuses["place"] == "skipped"
    # The transport stopped at its second tick (the monitor sees the command of the first).
    assert (record.log["phase"] == "transport").sum() == 1
    out = tmp_path / "aborted"
    out.mkdir()
    summary = write_run(out, record, {"scenario": SCENARIO.name, "mode": "physics"})
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["status"] == summary["status"] == "aborted"
    assert on_disk["failure"]["phase"] == "transport"
    assert (out / "report.html").is_file()
    assert (out / "timeseries.parquet").is_file()


def test_a_fake_phase_can_replace_the_task_and_its_failure_ends_the_run() -> None:
    class NoPort:
        name = "rcm_task"
        rows = ("approach", "insertion")

        def run(self, ctx: PhysicsContext) -> PhaseOutcome:
            return outcome(self.name, empty_log(), status="failed", reason="no port today")

    phases = (StartAtHome(), NoPort(), Place())
    record = run_physics(SCENARIO, phases=phases, fulcrum=FULCRUM)
    assert record.status == "failed"
    assert record.failure is not None
    assert record.failure.reason == "no port today"
    assert [o.status for o in record.phases] == ["success", "failed", "skipped"]


def test_progress_hears_every_tick_and_every_phase_end() -> None:
    class Recorder:
        def __init__(self) -> None:
            self.ended: list[str] = []
            self.ticks = 0

        def phase_ended(self, outcome: PhaseOutcome) -> None:
            self.ended.append(outcome.name)

        def tick(self, sample: WorldSample, previous: Command | None) -> None:
            self.ticks += 1

    recorder = Recorder()
    record = run_physics(
        SCENARIO, phases=(StartAtHome(), Pick()), fulcrum=FULCRUM, progress=recorder
    )
    assert record.status == "success"
    assert recorder.ended == ["home", "pick"]
    assert recorder.ticks == record.log.n > 0
