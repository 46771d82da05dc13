"""Physics mode of the main job: the task's phases run on the MuJoCo world with torque control.

One :class:`~trocar.sim.world.World` seeded by the scenario, a 1 ms control period, and the
phases of :mod:`trocar.task.phases` in order (:func:`physics_phases`): home, pick, transport, the
task at the port under the RCM loop, place, home. The runner (:func:`~trocar.task.phase.run_phases`)
stops at the first phase that does not succeed and skips the rest; every tick that ran is in the
record's log, from the first move of the pick to the last tick of the run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from trocar.errors import interrupt_of
from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import RCM_PHASES
from trocar.robots import iiwa14
from trocar.scenario import Scenario
from trocar.sim.loop import TickLog, empty_log
from trocar.sim.world import CONTROL_PERIOD, World
from trocar.task.context import PhysicsContext, PhysicsOptions
from trocar.task.faults import injector_for
from trocar.task.phase import Phase, outcome, run_phases, skipped
from trocar.task.phases import (
    Pick,
    Place,
    RcmTask,
    RegisterPort,
    ReturnHome,
    StartAtHome,
    Transport,
    VisionPick,
)
from trocar.task.progress import Progress, ProgressMonitor
from trocar.task.record import Failure, PhaseOutcome, PhaseStatus, RunRecord, RunStatus
from trocar.task.retract import retract
from trocar.task.safety import SafetyMonitor


def physics_phases(
    perception: str = "vision", port_source: str = "known"
) -> tuple[Phase[PhysicsContext], ...]:
    """The phases of the physics task, in order.

    Args:
        perception: The pick on ``"vision"`` or on the ``"ground-truth"`` pose.
        port_source: ``"vision"``: the port is registered by stereo first (``register_port``);
            ``"known"``: the task is planned with the scenario's port pose.
    """
    pick: Phase[PhysicsContext] = VisionPick() if perception == "vision" else Pick()
    first: tuple[Phase[PhysicsContext], ...] = (StartAtHome(),)
    if port_source == "vision":
        first += (RegisterPort(),)
    return (*first, pick, Transport(), RcmTask(), Place(), ReturnHome())


def run_physics(
    scenario: Scenario,
    *,
    options: PhysicsOptions | None = None,
    phases: Sequence[Phase[PhysicsContext]] | None = None,
    fulcrum: FloatArray,
    progress: Progress | None = None,
) -> RunRecord:
    """Run the task in physics and return its record (nothing is written here).

    Args:
        scenario: The validated scenario.
        options: Physics options; default :class:`~trocar.task.context.PhysicsOptions`.
        phases: The phases to run; default :func:`physics_phases` (tests replace or add one).
        fulcrum: The true trocar point (3,) [m] in W.
        progress: Told every tick and every phase's end (see :mod:`trocar.task.progress`).

    Returns:
        The record: ``status`` ``success``, ``failed`` or ``aborted`` with the failure.
    """
    o = options or PhysicsOptions()
    safety = (
        SafetyMonitor(scenario.safety, fulcrum=fulcrum, normal=scenario.port.X_WF[:3, 2])
        if scenario.safety.enabled
        else None
    )
    injector = injector_for(scenario)
    own = tuple(m for m in (injector, safety) if m is not None)
    o = replace(o, monitors=(*own, *o.monitors))
    if progress is not None:
        o = replace(o, monitors=(*o.monitors, ProgressMonitor(progress)))
    wall_start = time.perf_counter()
    order = physics_phases(o.perception, scenario.port.source) if phases is None else tuple(phases)
    target = scenario.pick.instrument
    # The touch cells only where a grasp reads them (execute_grasp asks for them).
    with World(seed=scenario.seed, instrument_name=target, sense_tactile=False) as world:
        prepare_table(world, scenario)
        world.reset(np.asarray(scenario.motion.start_q, dtype=np.float64))
        world.attach_faults(injector)
        ctx = PhysicsContext(
            scenario=scenario, options=o, world=world, X_WI_rest=world.body_pose(target)
        )
        try:
            result = run_phases(
                order, ctx, on_outcome=None if progress is None else progress.phase_ended
            )
        except BaseException as error:
            outcomes, log = _cut_short(error, order, world.journal)
            failed = outcomes[len(getattr(error, "outcomes", ()))]
            error.record = _record(  # type: ignore[attr-defined]
                ctx, outcomes, log, failed, fulcrum, wall_start, world.mujoco_warnings
            )
            raise
        outcomes, log, abort = list(result.outcomes), result.log, None
        if safety is not None and safety.trip is not None and safety.sample is not None:
            rows, abort = retract(ctx, safety.trip, safety.sample, fulcrum=fulcrum)
            at = outcomes.index(result.failed) + 1 if result.failed else len(outcomes)
            for row in (r for r in rows if r is not None):
                if progress is not None:
                    progress.phase_ended(row)
                outcomes.insert(at, row)
                at += 1
                log = log + row.log if log.n else row.log
        warnings = world.mujoco_warnings
    record = _record(ctx, outcomes, log, result.failed, fulcrum, wall_start, warnings)
    if abort is not None:
        record = replace(record, facts={**record.facts, "abort": abort})
    return record


def prepare_table(world: World, scenario: Scenario) -> None:
    """Place the instruments as ``[table]`` says and scale the lights as ``[camera]`` says.

    The scene's own layout (no placement, no jitter) is left as the world settled it, so that
    runs of scenarios without a ``[table]`` stay bit-identical to those before the keys existed.
    """
    from trocar.scenario.table import instrument_poses
    from trocar.sim.lighting import scale_lights
    from trocar.sim.placement import place_instruments

    table = scenario.table
    if table.instruments or table.jitter_xy > 0.0 or table.jitter_yaw_deg > 0.0:
        place_instruments(world, instrument_poses(table, scenario.seed))
    if scenario.camera.light_scale != 1.0:
        scale_lights(world.model, scenario.camera.light_scale)


def _record(
    ctx: PhysicsContext,
    outcomes: Sequence[PhaseOutcome],
    log: TickLog,
    failed: PhaseOutcome | None,
    fulcrum: FloatArray,
    wall_start: float,
    warnings: int,
) -> RunRecord:
    """The run's record from its outcomes and log (``failed``: the first that did not succeed)."""
    facts = physics_facts(log, outcomes, ctx)
    facts.update(mujoco_warnings=warnings, rcm_loop="on" if ctx.options.rcm_loop else "off")
    status: RunStatus = "success"
    failure = None
    if failed is not None:
        statuses: dict[str, RunStatus] = {
            "aborted": "aborted",
            "interrupted": "interrupted",
            "error": "error",
        }
        status = statuses.get(failed.status, "failed")
        part = next((p for p in failed.parts if not p.ok), failed)
        failure = Failure(phase=part.name, reason=part.reason)
    return RunRecord(
        scenario=ctx.scenario,
        mode="physics",
        status=status,
        failure=failure,
        phases=tuple(outcomes),
        log=log,
        fulcrum=fulcrum,
        wall_time_s=time.perf_counter() - wall_start,
        facts=facts,
        images=ctx.images,
    )


def _cut_short(
    error: BaseException, order: Sequence[Phase[PhysicsContext]], journal: Sequence[TickLog]
) -> tuple[list[PhaseOutcome], TickLog]:
    """The outcomes and the log of a run an interrupt or an exception ended in some phase.

    The phases before it keep their outcomes; the phase it happened in gets the ticks it ran (from
    the world's journal, which every tick loop appends to) under the name of its last logged row,
    ``interrupted`` or ``error``; the rest are skipped.
    """
    done: tuple[PhaseOutcome, ...] = getattr(error, "outcomes", ())
    # The finished phases' logs are the first journal entries, in order.
    ran = sum(o.log.n for o in done)
    first = int(np.searchsorted(np.cumsum([0, *(entry.n for entry in journal)]), ran))
    own = empty_log()
    for entry in journal[first:]:
        own = own + entry
    interrupted = interrupt_of(error) is not None
    status: PhaseStatus = "interrupted" if interrupted else "error"
    reason = "interrupted (Ctrl-C)" if interrupted else f"{type(error).__name__}: {error}"
    phase = order[len(done)]
    parts = _cut_parts(phase.rows, own, status, reason) if phase.rows != (phase.name,) else ()
    current = outcome(phase.name, own, status=status, reason=reason, parts=parts)
    last = next((p.name for p in parts if p.status == status), phase.name)
    later = skipped(order[len(done) + 1 :], f"not run: {last} {status}")
    log = empty_log()
    for part in (*done, current):
        log = log + part.log
    return [*done, current, *later], log


def _cut_parts(
    rows: tuple[str, ...], log: TickLog, status: PhaseStatus, reason: str
) -> tuple[PhaseOutcome, ...]:
    """Rows of a phase with sub-phases cut short: those that ran, the one it stopped in, the rest.

    The ticks' phase labels come in runs, one per sub-phase in the order of ``rows``; the runs
    before the last ran to their end, the last is the one the run stopped in.
    """
    labels = np.asarray(log["phase"])
    starts = [0, *(np.flatnonzero(labels[1:] != labels[:-1]) + 1).tolist()] if log.n else []
    bounds = list(zip(starts, [*starts[1:], log.n], strict=True)) if log.n else []
    parts: list[PhaseOutcome] = []
    for k, (a, b) in enumerate(bounds):
        piece = TickLog(arrays={key: v[a:b] for key, v in log.arrays.items()})
        stopped = k == len(bounds) - 1
        parts.append(
            outcome(
                str(labels[a]),
                piece,
                status=status if stopped else "success",
                reason=reason if stopped else "",
            )
        )
    if not parts:
        parts.append(PhaseOutcome(name=rows[0], status=status, reason=reason))
    why = f"not run: {parts[-1].name} {status}"
    parts += [PhaseOutcome(name=row, status="skipped", reason=why) for row in rows[len(parts) :]]
    return tuple(parts)


def physics_facts(
    log: TickLog, outcomes: Sequence[PhaseOutcome], ctx: PhysicsContext
) -> dict[str, Any]:
    """The physics blocks of the summary: grasp with its slip over the run, timing, torques."""
    facts: dict[str, Any] = {"free_space": {}}
    for done in outcomes:
        own = dict(done.facts)
        facts["free_space"].update(own.pop("free_space", {}))
        facts.update(own)
    phase = np.asarray(log["phase"])
    if ctx.grasp is not None and "grasp" in facts:
        facts["grasp"] = {**facts["grasp"], **_slip(log, phase, ctx.grasp.slip_max_m)}
    if not log.n:
        return facts
    in_port = np.isin(phase, (*RCM_PHASES, "approach"))
    rim = np.asarray(log["rim_force"], dtype=np.float64)
    tau = np.asarray(log["tau"], dtype=np.float64)
    facts.update(
        rim_force_max_n=float(rim[in_port].max(initial=0.0)),
        rim_contact_s=float((rim[in_port] > 0.0).sum() * CONTROL_PERIOD),
        controller_tick_p50_s=float(np.percentile(log.tick_s, 50)),
        controller_tick_p99_s=float(np.percentile(log.tick_s, 99)),
        real_time_factor=log.n * CONTROL_PERIOD / log.wall_s,
        real_time_factor_note="simulated over wall time of every tick of the run (one process; "
        "planning between the phases not included)",
        simulated_time_s=log.n * CONTROL_PERIOD,
        saturated_ticks=log.saturated_ticks,
        rcm_loop_ik_failures=log.ik_failures,
        joint_error_max_rad=float(np.asarray(log["q_error_max"]).max()),
        torque_max_fraction=float(np.max(np.abs(tau) / np.asarray(iiwa14.TAU_MAX))),
    )
    return facts


def _slip(log: TickLog, phase: np.ndarray, in_grasp: float) -> dict[str, Any]:
    """Slip of the whole run: every tick the hand held the instrument (finite slip)."""
    slip_m = np.asarray(log["slip_m"], dtype=np.float64)
    slip_rad = np.asarray(log["slip_rad"], dtype=np.float64)
    held = np.isfinite(slip_m)
    in_port = np.isin(phase, RCM_PHASES) & held
    return {
        "slip_max_m_in_grasp": in_grasp,
        "slip_max_m": float(slip_m[held].max(initial=0.0)),
        "slip_max_rad": float(slip_rad[held].max(initial=0.0)),
        "slip_in_port_range_m": float(np.ptp(slip_m[in_port])) if in_port.any() else None,
        "slip_max_m_per_phase": {
            name: float(slip_m[(phase == name) & held].max())
            for name in dict.fromkeys(phase[held].tolist())
        },
    }


__all__ = ["PhysicsOptions", "physics_facts", "physics_phases", "prepare_table", "run_physics"]
