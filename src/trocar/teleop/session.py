"""A teleoperation session in physics: :class:`TeleopSession` (the Python API of ``trocar.teleop``).

:meth:`TeleopSession.start` builds the physics world of the scenario and runs the automatic part
of the task: home, the pick, the transport and the entry (approach and insertion under the RCM
loop). The surgeon, or code, then moves the master (:meth:`~TeleopSession.move_master`,
:meth:`~TeleopSession.nudge`, :meth:`~TeleopSession.set_clutch`), and :meth:`~TeleopSession.run`
advances the physics: every 1 ms tick the tip target of the :class:`TipCommander` (scaled, within
the body's limits, tremor-filtered) is solved by the exact pivot IK and tracked under the RCM loop
(:class:`~trocar.teleop.controller.TeleopController`), with the run's monitors and the safety
monitor of ``[safety]`` (:class:`~trocar.task.safety.SafetyMonitor`) watching every tick, the
automatic part's included (a trip there ends :meth:`~TeleopSession.start` with the safety
retraction and False). A safety trip stops the session; :meth:`~TeleopSession.finish` then
runs the safety retraction (hold, out along the measured shaft with the pivot point yielding to
the wall force) and the summary says ``aborted`` with the ``abort`` block, as ``trocar run`` does.
:meth:`~TeleopSession.finish` pulls the instrument out along its shaft and writes the session as
a run directory (the teleoperated ticks are the ``pivot`` phase, noted as teleoperated) that
``trocar view`` replays and ``trocar video`` renders.
"""

from __future__ import annotations

import time
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar import __version__
from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk
from trocar.scenario import Scenario
from trocar.sim.loop import Monitor, TickLog, empty_log, run_loop
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD, World
from trocar.task.context import INSTRUMENT, PhysicsContext, PhysicsOptions
from trocar.task.motion import LostInstrument
from trocar.task.phase import loop_status, outcome, run_phases
from trocar.task.phases import Pick, StartAtHome, Transport
from trocar.task.physics import physics_facts
from trocar.task.record import Failure, PhaseOutcome, RunRecord
from trocar.task.retract import retract
from trocar.task.run import true_fulcrum
from trocar.task.rundir import create_run_dir, write_atomic, write_json
from trocar.task.safety import SafetyMonitor
from trocar.task.writer import write_run
from trocar.teleop.commander import TeleopOptions, TipCommander
from trocar.teleop.controller import TeleopController
from trocar.teleop.entry import Entry


class TeleopError(TrocarError):
    """The session is used out of order (not started, or already finished)."""


class TeleopSession:
    """Teleoperation of the instrument tip in physics (see the module docstring).

    Args:
        scenario: The validated scenario (its port, instrument, wall and seed).
        options: Scaling, tremor filter and limits; default :class:`TeleopOptions`.
        physics: Physics options (the RCM loop, monitors); default ``PhysicsOptions()``.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        options: TeleopOptions | None = None,
        physics: PhysicsOptions | None = None,
    ) -> None:
        """Keep the settings; nothing runs until :meth:`start`."""
        self.scenario = scenario
        self.options = options or TeleopOptions()
        self.physics = physics or PhysicsOptions()
        self.world: World | None = None
        self.ctx: PhysicsContext | None = None
        self.commander: TipCommander | None = None
        self.controller: TeleopController | None = None
        self.outcomes: list[PhaseOutcome] = []
        self.logs: list[TickLog] = []
        self.sample: WorldSample | None = None
        self.stop_reason = ""
        self._fulcrum: FloatArray | None = None
        self.safety: SafetyMonitor | None = None
        self._started = time.perf_counter()

    def start(self, monitors: tuple[Monitor, ...] = ()) -> bool:
        """Run the automatic part (home, pick, transport, approach, insertion).

        Args:
            monitors: Extra monitors of every tick from here on (e.g. a live view's progress).

        Returns:
            Whether it succeeded (the surgeon can take over); else :attr:`outcomes` say why.
        """
        s = self.scenario
        self.physics = replace(self.physics, monitors=(*self.physics.monitors, *monitors))
        world = World(seed=s.seed, instrument_name=INSTRUMENT)
        world.reset(np.asarray(s.motion.start_q, dtype=np.float64))
        self._fulcrum = true_fulcrum(world.scene, s)
        if s.safety.enabled:
            self.safety = SafetyMonitor(s.safety, fulcrum=self._fulcrum, normal=s.port.X_WF[:3, 2])
        safety = () if self.safety is None else (self.safety,)
        auto = replace(self.physics, monitors=(*safety, *self.physics.monitors))
        ctx = PhysicsContext(
            scenario=s, options=auto, world=world, X_WI_rest=world.body_pose(INSTRUMENT)
        )
        self.world, self.ctx = world, ctx
        entry = Entry()
        result = run_phases((StartAtHome(), Pick(), Transport(), entry), ctx)
        self.outcomes = list(result.outcomes)
        self.logs = [result.log]
        trip = None if self.safety is None else self.safety.trip
        if trip is not None and self.safety is not None and self.safety.sample is not None:
            # The monitor stopped the automatic part: the safety retraction, as trocar run does.
            self.stop_reason = trip.reason
            rows, _ = retract(ctx, trip, self.safety.sample, fulcrum=self._fulcrum)
            self.outcomes += [row for row in rows if row is not None]
            return False
        setup, X_EI, plan = ctx.setup, ctx.X_EI, ctx.plan
        if result.failed is not None or setup is None or X_EI is None or plan is None:
            return False
        self.sample = world.sense()
        # Hand over where the insertion's plan ends (its last reference), so that the first
        # teleoperated reference continues it: the tip target starts at the planned tip.
        q0 = next(g.q_end for g in reversed(plan.trajectory.segments) if g.phase == "insertion")
        tip0 = (setup.X_WB @ fk(q0) @ setup.X_ET)[:3, 3]
        self.commander = TipCommander(
            setup.X_WF, tip0, max_insertion=s.instrument.max_insertion,
            options=self.options, period=CONTROL_PERIOD,
        )  # fmt: skip
        self.controller = TeleopController(
            setup, self.commander, q0=q0, X_EI=X_EI, roll=ctx.roll,
            hand=world.hand_targets, rcm_loop=self.physics.rcm_loop,
            loop=entry.loop[0] if entry.loop else None,
        )  # fmt: skip
        return True

    def _live(self) -> tuple[World, TeleopController, TipCommander]:
        if self.world is None or self.controller is None or self.commander is None:
            raise TeleopError("the session has not started, or its start failed (see outcomes)")
        if self.stop_reason:
            raise TeleopError(f"the session has stopped: {self.stop_reason}")
        return self.world, self.controller, self.commander

    def move_master(self, p_M: npt.ArrayLike) -> None:
        """The master is at ``p_M`` (3,) [m] in W (the tip follows, scaled, with the clutch in)."""
        self._live()[2].move_master(p_M)

    def nudge(self, d_M: npt.ArrayLike) -> None:
        """Move the master by ``d_M`` (3,) [m] in W: the tip target moves by ``scale d_M``."""
        self._live()[2].nudge(d_M)

    def command_tip(self, d_tip: npt.ArrayLike) -> None:
        """Move the tip target by ``d_tip`` (3,) [m] in W (the master by ``d_tip / scale``)."""
        self.nudge(np.asarray(d_tip, dtype=np.float64) / self.options.scale)

    def set_clutch(self, engaged: bool) -> None:
        """Engage or release the clutch (released: the master moves without the tip)."""
        self._live()[2].set_clutch(engaged)

    @property
    def tip_target(self) -> FloatArray:
        """The filtered tip target now (3,) [m] in W."""
        return self._live()[2].position.copy()

    @property
    def fulcrum(self) -> FloatArray:
        """The true trocar point (3,) [m] in W, as the simulation places it."""
        if self._fulcrum is None:
            raise TeleopError("the session has not started")
        return self._fulcrum.copy()

    def run(self, seconds: float) -> WorldSample:
        """Advance the physics by ``seconds`` [s] of simulated time; the last sample.

        Raises:
            TeleopError: Not started, or stopped by a monitor (the reason is kept).
        """
        world, controller, _ = self._live()
        ticks = max(1, round(seconds / CONTROL_PERIOD))
        safety = () if self.safety is None else (self.safety,)
        monitors = (LostInstrument(), *safety, *self.physics.monitors)
        result = run_loop(world, controller, ticks, monitors=monitors)
        self.logs.append(result.log)
        if result.stop is not None:
            self.stop_reason = loop_status(result)[1]
        self.sample = world.sense()
        return self.sample

    def finish(
        self, out: Path | str | None = None, *, root: Path | str = Path("runs")
    ) -> tuple[Path, dict[str, Any]]:
        """Retract the instrument along its shaft and write the session's run directory.

        Args:
            out: The run directory (new or empty); default ``root/<UTC stamp>-<scenario>-teleop``.
            root: Parent of the default run directory.

        Returns:
            The run directory and its summary.
        """
        if self.world is None or self.ctx is None:
            raise TeleopError("the session has not started")
        teleop_log = _joined(self.logs[1:])
        trip = None if self.safety is None else self.safety.trip
        self.outcomes.append(
            outcome(
                "pivot",
                teleop_log,
                note="teleoperated",
                facts={"teleop": self._facts()},
                status="aborted" if trip is not None else "success",
                reason="" if trip is None else trip.reason,
            )
        )
        retraction, abort = empty_log(), None
        if self.safety is not None and trip is not None and self.safety.sample is not None:
            rows, abort = retract(self.ctx, trip, self.safety.sample, fulcrum=self.fulcrum)
            for row in (r for r in rows if r is not None):
                self.outcomes.append(row)
                retraction = retraction + row.log if retraction.n else row.log
        elif self.controller is not None and not self.stop_reason:
            duration = self.controller.retract(
                self.scenario.motion.approach_height, self.options.retract_speed
            )
            ticks = round(duration / CONTROL_PERIOD) + 200
            result = run_loop(self.world, self.controller, ticks, monitors=(LostInstrument(),))
            retraction = result.log
            status, reason = loop_status(result)
            self.outcomes.append(outcome("retraction", retraction, status=status, reason=reason))
        log = _joined([*self.logs, retraction])
        run_dir = create_run_dir(f"{self.scenario.name}-teleop", _path(out), Path(root))
        write_atomic(run_dir / "scenario.toml", self.scenario.to_toml().encode())
        failed = next((o for o in self.outcomes if o.status != "success"), None)
        facts = physics_facts(log, self.outcomes, self.ctx)
        facts.update(mujoco_warnings=self.world.mujoco_warnings, teleop=self._facts())
        if abort is not None:
            facts["abort"] = abort
        status = "aborted" if abort is not None else "success" if failed is None else "failed"
        record = RunRecord(
            scenario=self.scenario, mode="physics",
            status=status,
            failure=None if trip is None else Failure(phase="pivot", reason=trip.reason),
            phases=tuple(self.outcomes), log=log,
            fulcrum=self.fulcrum,
            wall_time_s=time.perf_counter() - self._started, facts=facts,
        )  # fmt: skip
        summary: dict[str, Any] = {
            "scenario": self.scenario.name,
            "mode": "physics",
            "teleoperated": True,
            "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "trocar_version": __version__,
            "seed": self.scenario.seed,
        }
        write_json(run_dir / "summary.json", {**summary, "status": "running"})
        written = write_run(run_dir, record, summary)
        self.world.close()
        self.world = None
        return run_dir, written

    def _facts(self) -> dict[str, Any]:
        o = self.options
        return {
            "scale": o.scale,
            "tremor_hz": o.tremor_hz,
            "max_speed_m_s": o.max_speed,
            "min_depth_m": o.min_depth,
            "unreachable_ticks": 0 if self.controller is None else self.controller.unreachable,
            "stopped": self.stop_reason or None,
        }


def _joined(logs: list[TickLog]) -> TickLog:
    out = empty_log()
    for log in logs:
        out = out + log
    return out


def _path(out: Path | str | None) -> Path | None:
    return None if out is None else Path(out)


__all__ = ["TeleopError", "TeleopSession"]
