"""Physics mode of the main job: the task run on the MuJoCo world with torque control.

Sequence (one :class:`~trocar.sim.world.World` seeded by the scenario, 1 ms control period):

1. ``home``: the arm is reset at ``scenario.motion.start_q`` (hand open, instruments at rest).
2. ``pick``: a joint move to the pregrasp of ``instrument_1`` planned from its ground-truth pose
   (:func:`~trocar.planning.grasp.plan_top_down_grasp`), then the grasp executor
   (:func:`~trocar.sim.grasp.execute_grasp`: descend, close to force, force-closure check, lift,
   hold). The executor resets the world at the pregrasp it starts from (a jump of the arm by its
   tracking error, well under 1e-4 rad; the clock restarts). A failed grasp ends the run here.
3. ``transport``: the tool-in-hand transform is *measured* (``X_ET = (X_WB fk(q))^-1 X_WI
   T_I(roll)``, ``X_WI`` from the tracker, ``T_I`` the tip frame turned about the shaft by the
   first of :data:`ROLL_OFFSETS` that plans), the controller's payload set to the instrument's
   mass at its measured centre of mass, the pivot task planned from there and its approach (a
   joint move to above the port) run with the RCM loop off.
4. Above the port the tool is measured again and the task (approach, insertion, pivot, still,
   pivot_reverse, still, retraction) re-planned by
   :func:`~trocar.planning.pivot_task.plan_pivot_task` and executed tick by tick
   (:func:`~trocar.task.execution.execute`): computed torque, the hand servos holding the targets
   the grasp ended with, the abdominal wall (:class:`~trocar.sim.wall.AbdominalWall`) every tick,
   and the adaptive RCM loop (:class:`~trocar.control.rcm_loop.RcmLoop`, 100 Hz, tracker pose)
   correcting the joint reference during the RCM phases unless switched off.
5. ``place``: the instrument is put back where it was picked
   (:func:`~trocar.planning.grasp.plan_place`, from the grasp transform measured after the
   retraction): a joint move to above that spot, down to :data:`RELEASE_HEIGHT` above it, the
   hand opens, the hand rises. ``home``: a joint move back to ``start_q``. The instrument is left
   to rest for the home move; its pose against the one it was picked from is the place error.

Logged per tick from the transport on (see :mod:`trocar.task.execution`): the kinematic mode's
columns, measured (``q``, ``qd`` from the joints, ``tip``/``axis`` from the instrument's sites,
``flange`` from the flange site, ``fulcrum`` from the scene's ``fulcrum_<port>`` site, ``tip_ref``
from the plan), with ``wall_force`` the magnitude the wall model applied, plus ``rim_force`` (the
normal force of the instrument's contacts with the phantom: the shaft on the port's rim),
``slip_m``/``slip_rad`` (instrument pose in the palm frame against the one at the end of closing;
NaN after the release), ``tau1..tau7`` (applied torques) and ``q_error_max`` (largest joint
tracking error against the corrected reference).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from trocar.control.computed_torque import ComputedTorqueController
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose
from trocar.geometry.so3 import rotation_distance
from trocar.kinematics import fk
from trocar.planning.grasp import PlacePlan, plan_place, plan_top_down_grasp
from trocar.planning.pivot_task import PHASES, TaskPlan, plan_pivot_task
from trocar.planning.trajectory import SampledTrajectory, Segment, Trajectory, joint_move, still
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.robots import bh282, iiwa14
from trocar.scenario import Scenario
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.grasp import GraspResult, execute_grasp, hand_instrument_contacts
from trocar.sim.kinematic import GroundTruth
from trocar.sim.wall import AbdominalWall
from trocar.sim.world import CONTROL_PERIOD, World
from trocar.task.execution import Log, execute, sample_configurations, tip_frame
from trocar.task.metrics import RCM_PHASES
from trocar.task.run import (
    _planned_tips,
    _results,
    _write_timeseries,
    measure,
    task_limits,
    true_fulcrum,
)
from trocar.task.rundir import write_json

#: The instrument the task picks.
INSTRUMENT = "instrument_1"
#: Fraction of the joint speed limits of the short moves near the table (pick, place).
PICK_SPEED_FRACTION = 0.2
#: Settling time appended to the move from home to the pregrasp [s].
PICK_SETTLE_S = 0.3
#: Settling time above the port before the tool is measured again [s].
TRANSPORT_SETTLE_S = 0.5
#: Height above its resting pose at which the instrument is let go [m].
RELEASE_HEIGHT = 0.002
#: Time the hand takes to open at the release, and the time it is given in all [s].
RELEASE_OPEN_S, RELEASE_S = 0.3, 0.6
#: Settling time at home [s].
HOME_SETTLE_S = 0.3
#: Largest distance of the put-down instrument from where it was picked still counted a place [m].
PLACE_TOLERANCE_M = 0.005
#: Rolls of the tip frame about the shaft (:func:`~trocar.task.execution.tip_frame`) tried in
#: order when the task is planned with the measured grasp [rad]: the first one the pivot planner
#: plans in full is used for the whole run. The measured grasp holds the tool 0.18 m beside the
#: flange axis (the scenario's nominal ``X_ET``: 0.095 m), so with the grasp's own roll (0) the
#: arm cannot reach the insertion start of ports F3 and F4.
ROLL_OFFSETS = tuple(float(a) for a in np.deg2rad([0, 90, -90, 180, 45, -45, 135, -135]))
#: Slip beyond which the instrument counts as lost from the hand [m].
LOST_SLIP_M = 0.05
#: Phases after the pick, in order (the rows of a run that fails before the transport).
_LATER = ("transport", *PHASES, "place", "home")


@dataclass(frozen=True, slots=True)
class PhysicsOptions:
    """Options of a physics run.

    Attributes:
        rcm_loop: Whether the adaptive RCM loop corrects the reference (False: it only logs).
            Off, the joint plan made with the tool measured above the port is tracked as it is:
            on rp3b the shaft then passes up to 0.25 mm from the trocar point while pivoting
            (the arm's tracking error and the instrument's give in the hand), against 0.32 um
            with the loop.
        grasp_pose_error: Added to the ground-truth instrument position the grasp is planned
            from (3,) [m] in W (a stand-in for a perception error; tests use it to miss).
        grasp_jitter_m: Standard deviation [m] of a seeded horizontal offset (x, y in W, drawn
            from ``numpy.random.default_rng(scenario.seed)``) added to that position as well, so
            that runs with different seeds grasp the handle a few mm apart and differ
            (``trocar bench sim``); 0 (the default): no offset, and the run does not depend on
            the seed (no tracker noise by default).
    """

    rcm_loop: bool = True
    grasp_pose_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grasp_jitter_m: float = 0.0


def _row(name: str, status: str, duration: float = 0.0, reason: str = "") -> dict[str, Any]:
    row: dict[str, Any] = {
        "name": name,
        "status": status,
        "planning_time_s": 0.0,
        "duration_s": duration,
        "start_s": None,
        "samples": 0,
    }
    if reason:
        row["reason"] = reason
    return row


def _controller(X_EI: FloatArray | None) -> ComputedTorqueController:
    """Computed torque with the instrument as payload at its measured pose (None: no payload)."""
    dynamics = ArmDynamicsModel()
    if X_EI is not None:
        dynamics.hold_instrument(X_EI)
    return ComputedTorqueController(dynamics)


def _measure_tool(world: World) -> FloatArray:
    """``X_EI`` from the tracker and the arm's own kinematics (flange ``X_WB fk(q)``)."""
    X_WE = np.asarray(world.scene.X_WB) @ fk(world.q)
    return invert_pose(X_WE) @ world.tracker_pose(INSTRUMENT)


def _plan_task(
    scenario: Scenario, world: World, X_EI: FloatArray, rolls: tuple[float, ...]
) -> tuple[TaskPlan, float, PortSetup]:
    """The task planned from the current arm pose with the first roll of ``rolls`` that plans.

    Returns ``(plan, roll, setup)``; when no roll plans, the first roll's (failed) plan.
    """
    motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
    first: tuple[TaskPlan, float, PortSetup] | None = None
    for roll in rolls:
        X_ET = X_EI @ tip_frame(roll)
        setup = PortSetup(X_WF=scenario.port.X_WF, X_WB=world.scene.X_WB, X_ET=X_ET)
        plan = plan_pivot_task(
            setup, motion, world.q, task_limits(scenario), scenario.planner.options()
        )
        if plan.success:
            return plan, roll, setup
        first = first or (plan, roll, setup)
    assert first is not None
    return first


def _move_to(world: World, q_goal: FloatArray) -> None:
    """Joint move from the current configuration to ``q_goal`` (hand open), then settle."""
    speed = PICK_SPEED_FRACTION * np.asarray(iiwa14.QD_MAX)
    seg = joint_move("pick", world.q, q_goal, joint_speed=speed, joint_acceleration=2.0 * speed)
    controller = _controller(None)
    model = controller.dynamics
    assert isinstance(model, ArmDynamicsModel)
    zero = np.zeros(iiwa14.N_JOINTS)
    for t in np.arange(0.0, seg.duration + PICK_SETTLE_S, CONTROL_PERIOD):
        qr, qdr, qddr = (a[0] for a in seg.sample(np.array([min(t, seg.duration)])))
        if t > seg.duration:
            qdr, qddr = zero, zero
        model.set_hand_qpos(world.hand_qpos)
        world.step(controller.update(world.q, world.qd, qr, qdr, qddr).tau)


def _pick(
    world: World, scenario: Scenario, o: PhysicsOptions, summary: dict[str, Any]
) -> tuple[GraspResult | None, float, int, str]:
    """Plan and run the grasp; ``(result, pick time [s], warnings before it, failure reason)``."""
    X_WI = world.tracker_pose(INSTRUMENT)
    X_WI[:3, 3] += np.asarray(o.grasp_pose_error)
    if o.grasp_jitter_m > 0.0:
        jitter = np.random.default_rng(scenario.seed).normal(0.0, o.grasp_jitter_m, 2)
        X_WI[:2, 3] += jitter
        summary["grasp_jitter_offset_m"] = [float(v) for v in jitter]
    plan = plan_top_down_grasp(X_WI)
    if not plan.success:
        reason = f"grasp planning: {plan.reason}"
        summary["grasp"] = {"success": False, "reason": reason, "epsilon": 0.0}
        return None, 0.0, 0, reason
    _move_to(world, plan.q[0])
    t_move, warnings = world.time, world.mujoco_warnings
    grasp = execute_grasp(world, plan, name=INSTRUMENT)
    summary["grasp"] = {
        "success": grasp.success,
        "reason": grasp.reason,
        "epsilon": grasp.epsilon,
        "force_closure": grasp.force_closure,
        "finger_forces_n": grasp.finger_forces,
        "contacts": int(grasp.contacts.positions.shape[0]),
        "slip_max_m": grasp.slip_max_m,
        "slip_max_rad": grasp.slip_max_rad,
        "lifted_height_m": grasp.lifted_height_m,
        "duration_s": float(grasp.t[-1]) if grasp.t.size else 0.0,
        "mujoco_warnings": grasp.mujoco_warnings,
        "tactile_n": [float(v) for v in grasp.tactile],
    }
    pick_time = t_move + (float(grasp.t[-1]) if grasp.t.size else 0.0)
    return grasp, pick_time, warnings + grasp.mujoco_warnings, grasp.reason


def _failed_early(
    world: World,
    run_dir: Path,
    summary: dict[str, Any],
    rows: list[dict[str, Any]],
    later: tuple[str, ...] = _LATER,
    **facts: Any,
) -> dict[str, Any]:
    """Finish the run directory of a run that failed before the transport (no time series)."""
    reason = facts["failure"]["reason"]
    rows += [_row(p, "skipped", reason=f"not run: {reason}") for p in later]
    summary.update(facts, phases=rows, columns=_empty_timeseries(run_dir))
    summary.pop("phase_in_progress", None)
    world.close()
    write_json(run_dir / "summary.json", summary)
    return summary


def _place_trajectory(
    q0: FloatArray, place: PlacePlan, home: FloatArray, speed: FloatArray, acceleration: FloatArray
) -> tuple[Trajectory, Trajectory]:
    """(down to the release, release and home): joint moves, ``speed`` for the long ones."""
    slow = PICK_SPEED_FRACTION * np.asarray(iiwa14.QD_MAX)

    def move(phase: str, a: FloatArray, b: FloatArray, fast: bool) -> Segment:
        v, acc = (speed, acceleration) if fast else (slow, 2.0 * slow)
        return joint_move(phase, a, b, joint_speed=v, joint_acceleration=acc)

    down = Trajectory(
        [move("place", q0, place.q[0], True), move("place", place.q[0], place.q[1], False)]
    )
    up = Trajectory(
        [
            still("place", place.q[1], RELEASE_S),
            move("place", place.q[1], place.q[2], False),
            move("home", place.q[2], home, True),
            still("home", home, HOME_SETTLE_S),
        ]
    )
    return down, up


def _place_and_home(
    world: World,
    scenario: Scenario,
    wall: AbdominalWall,
    setup: PortSetup,
    X_HI0: FloatArray,
    X_WI_rest: FloatArray,
    summary: dict[str, Any],
) -> tuple[list[SampledTrajectory], list[Log], list[Trajectory]]:
    """Put the instrument back at ``X_WI_rest`` and go home; fills ``summary["place"]``."""
    X_EI = _measure_tool(world)
    place = plan_place(X_WI_rest, invert_pose(bh282.X_EH) @ X_EI)
    summary["place"] = {"success": False, "reason": place.reason, "margin_rad": place.margin}
    if not place.success:
        return [], [], []
    limits = task_limits(scenario)
    home = np.asarray(scenario.motion.start_q, dtype=np.float64)
    down, up = _place_trajectory(
        world.q, place, home, limits.joint_speed, limits.joint_acceleration
    )
    held = down.sample(CONTROL_PERIOD)
    log_down = execute(
        world, held, _controller(X_EI), wall, name=INSTRUMENT, X_HI0=X_HI0, setup=setup
    )
    released = up.sample(CONTROL_PERIOD)
    n = released.t.size
    opening = np.clip(released.t / RELEASE_OPEN_S, 0.0, 1.0)[:, None]
    hand = (1.0 - opening) * world.hand_targets[None, :]
    log_up = execute(
        world,
        released,
        _controller(None),
        wall,
        name=INSTRUMENT,
        X_HI0=X_HI0,
        setup=setup,
        hand=hand,
        holding=np.zeros(n, dtype=np.bool_),
    )
    X_WI = world.body_pose(INSTRUMENT)
    error = float(np.linalg.norm(X_WI[:3, 3] - X_WI_rest[:3, 3]))
    contacts = hand_instrument_contacts(world, INSTRUMENT).positions.shape[0]
    reason = ""
    if contacts:
        reason = f"the hand still touches the instrument at home ({contacts} contacts)"
    elif error > PLACE_TOLERANCE_M:
        reason = f"put down {1e3 * error:.1f} mm from where it was picked (> {PLACE_TOLERANCE_M} m)"
    summary["place"] = {
        "success": not reason,
        "reason": reason,
        "margin_rad": place.margin,
        "release_height_m": RELEASE_HEIGHT,
        "position_error_m": error,
        "height_error_m": float(X_WI[2, 3] - X_WI_rest[2, 3]),
        "rotation_error_rad": float(rotation_distance(X_WI_rest[:3, :3], X_WI[:3, :3])),
        "hand_contacts_at_home": int(contacts),
    }
    return [held, released], [log_down, log_up], [down, up]


def run_physics(
    scenario: Scenario,
    run_dir: Path,
    summary: dict[str, Any],
    *,
    options: PhysicsOptions | None = None,
) -> dict[str, Any]:
    """Run the task in physics and write ``timeseries.csv.gz`` (see the module docstring).

    ``summary["phase_in_progress"]`` names the phase being run (for an error or an interrupt);
    it is removed on return.

    Args:
        scenario: The validated scenario.
        run_dir: The run directory (``scenario.toml`` and a first ``summary.json`` written).
        summary: The summary so far; updated in place with the results.
        options: Physics options; default :class:`PhysicsOptions`.

    Returns:
        ``summary``, with the kinematic mode's keys plus ``grasp``, ``place``,
        ``mujoco_warnings``, ``controller_tick_p50_s``, ``controller_tick_p99_s``,
        ``real_time_factor``, ``rcm_loop``.
    """
    o = options or PhysicsOptions()
    wall_start = time.perf_counter()
    summary["rcm_loop"] = "on" if o.rcm_loop else "off"
    summary["phase_in_progress"] = "home"
    world = World(seed=scenario.seed, instrument_name=INSTRUMENT)
    world.reset(np.asarray(scenario.motion.start_q, dtype=np.float64))
    X_WI_rest = world.body_pose(INSTRUMENT)
    rows = [_row("home", "success")]

    summary["phase_in_progress"] = "pick"
    grasp, pick_time, warnings_pick, reason = _pick(world, scenario, o, summary)
    rows.append(_row("pick", "failed" if reason else "success", pick_time, reason))
    if grasp is None or reason:
        return _failed_early(
            world,
            run_dir,
            summary,
            rows,
            status="failed",
            failure={"phase": "pick", "reason": f"grasp failed: {reason}"},
            mujoco_warnings=warnings_pick,
            wall_time_s=time.perf_counter() - wall_start,
        )

    # Transport: plan the task with the tool-in-hand transform measured after the grasp (the
    # first roll of the tip frame that plans) and run its approach (a joint-space move to above
    # the port) with the RCM loop off.
    X_EI = _measure_tool(world)
    summary["phase_in_progress"] = "transport"
    plan1, roll, setup1 = _plan_task(scenario, world, X_EI, ROLL_OFFSETS)
    summary.update(
        X_ET_after_grasp=setup1.X_ET, X_ET_scenario=scenario.instrument.X_ET, tip_roll_rad=roll
    )
    if not plan1.trajectory.segments:
        reason = f"the task cannot be planned with the measured grasp: {plan1.reason}"
        rows.append(_row("transport", "failed", reason=reason))
        return _failed_early(
            world,
            run_dir,
            summary,
            rows,
            later=_LATER[1:],
            status="failed",
            failure={"phase": "transport", "reason": reason},
            mujoco_warnings=warnings_pick,
            wall_time_s=time.perf_counter() - wall_start,
        )
    wall = AbdominalWall(
        world.model,
        instrument=INSTRUMENT,
        X_WF=scenario.port.X_WF,
        stiffness=scenario.wall.stiffness,
    )
    first = plan1.trajectory.segments[0]
    transport = Trajectory(
        [replace(first, phase="transport"), still("transport", first.q_end, TRANSPORT_SETTLE_S)]
    )
    sampled1 = transport.sample(CONTROL_PERIOD)
    X_HI0 = grasp.X_palm_instrument
    log1 = execute(
        world, sampled1, _controller(X_EI), wall, name=INSTRUMENT, X_HI0=X_HI0, setup=setup1
    )

    # Above the port the hand has settled under the new gravity direction: measure the tool
    # again and plan the task from here with the same roll (its approach is now a short
    # correction move).
    summary["phase_in_progress"] = "planning"
    X_EI = _measure_tool(world)
    plan, _, setup = _plan_task(scenario, world, X_EI, (roll,))
    summary["X_ET_measured"] = setup.X_ET
    sampled2 = plan.trajectory.sample(CONTROL_PERIOD)
    summary["phase_in_progress"] = "execution"
    log2 = execute(
        world,
        sampled2,
        _controller(X_EI),
        wall,
        setup=setup,
        name=INSTRUMENT,
        X_HI0=X_HI0,
        gc=sample_configurations(plan, sampled2),
        rcm_loop=o.rcm_loop,
        tip=tip_frame(roll),
    )
    lost = bool(np.any(log2.slip_m > LOST_SLIP_M))
    parts, logs, trajectories = [sampled1, sampled2], [log1, log2], [transport, plan.trajectory]
    setups = [setup1, setup]
    if plan.success and not lost:
        summary["phase_in_progress"] = "place"
        more = _place_and_home(world, scenario, wall, setup, X_HI0, X_WI_rest, summary)
        parts += more[0]
        logs += more[1]
        trajectories += more[2]
        setups += [setup] * len(more[0])

    summary["phase_in_progress"] = "writing"
    offsets = np.cumsum([0.0] + [p.t.size * CONTROL_PERIOD for p in parts[:-1]])
    sampled = SampledTrajectory(
        t=np.concatenate([p.t + dt for p, dt in zip(parts, offsets, strict=True)]),
        segment=np.concatenate(
            [p.segment if k == 1 else np.full(p.t.size, -1) for k, p in enumerate(parts)]
        ),
        phase=np.concatenate([p.phase for p in parts]),
        q=np.concatenate([log.q for log in logs]),
        qd=np.concatenate([log.qd for log in logs]),
        qdd=np.concatenate([p.qdd for p in parts]),
    )
    log = sum(logs[1:], logs[0])
    fulcrum = true_fulcrum(world.scene, scenario)
    truth = GroundTruth(tip=log.tip, axis=log.axis, flange=log.flange, R_WT=log.R_WT)
    tip_ref = np.concatenate(
        [
            _planned_tips(traj, part, s)
            for traj, part, s in zip(trajectories, parts, setups, strict=True)
        ]
    )
    metrics = replace(measure(scenario, log.q, truth, fulcrum, tip_ref), wall_force=log.wall_force)
    extra: dict[str, Any] = {"slip_m": log.slip_m, "slip_rad": log.slip_rad}
    extra.update({f"tau{j + 1}": log.tau[:, j] for j in range(7)})
    extra.update(
        q_error_max=log.q_error,
        rcm_correction=log.rcm_correction,
        wall_active=log.wall_active.astype(np.float64),
        rim_force=log.rim_force,
    )
    columns = _write_timeseries(run_dir, sampled, truth, fulcrum, tip_ref, metrics, extra=extra)
    # The task's phase table counts its samples by segment index: only sampled2 keeps its own.
    limits = task_limits(scenario)
    results = _results(plan, sampled, metrics, limits, scenario, time.perf_counter() - wall_start)
    for row in results["phases"]:
        if row["start_s"] is not None:
            row["start_s"] += float(offsets[1])
    results["phases"] = [
        *rows,
        _timed_row(
            "transport",
            sampled,
            planning_time=sum(p.planning_time_s for p in plan1.phases),
            note="joint-space move from the lift pose to above the port (no collision planning), "
            "then the tool is measured again and the task re-planned",
        ),
        *results["phases"],
        *_place_rows(summary, sampled, plan.success and not lost),
    ]
    summary.update(results)
    in_port = np.isin(sampled.phase, (*RCM_PHASES, "approach"))
    summary.update(
        rim_force_max_n=float(log.rim_force[in_port].max(initial=0.0)),
        rim_contact_s=float((log.rim_force[in_port] > 0.0).sum() * CONTROL_PERIOD),
    )
    _check_lost(summary, log, sampled, metrics.e_rcm)
    _slip_summary(summary, grasp, log, sampled)
    tick = log.tick_s
    summary.update(
        columns=columns,
        mujoco_warnings=warnings_pick + log.warnings,
        controller_tick_p50_s=float(np.percentile(tick, 50)),
        controller_tick_p99_s=float(np.percentile(tick, 99)),
        real_time_factor=sampled.t.size * CONTROL_PERIOD / log.wall_s,
        real_time_factor_note="simulated over wall time of the ticks from the transport to home, "
        "one process (the grasp and planning not included)",
        simulated_time_s=pick_time + sampled.t.size * CONTROL_PERIOD,
        saturated_ticks=log.saturated_ticks,
        rcm_loop_ik_failures=log.ik_failures,
        joint_error_max_rad=float(log.q_error.max()),
        torque_max_fraction=float(np.max(np.abs(log.tau) / np.asarray(iiwa14.TAU_MAX))),
    )
    summary.pop("phase_in_progress", None)
    world.close()
    write_json(run_dir / "summary.json", summary)
    return summary


def _timed_row(
    name: str, sampled: SampledTrajectory, planning_time: float = 0.0, note: str = ""
) -> dict[str, Any]:
    """A successful phase's row from the samples of that phase name."""
    mask = sampled.phase == name
    row = _row(name, "success", float(mask.sum()) * CONTROL_PERIOD)
    row.update(
        planning_time_s=planning_time,
        start_s=float(sampled.t[mask][0]) if mask.any() else None,
        samples=int(mask.sum()),
    )
    if note:
        row["note"] = note
    return row


def _place_rows(
    summary: dict[str, Any], sampled: SampledTrajectory, attempted: bool
) -> list[dict[str, Any]]:
    """The rows of ``place`` and ``home``; a failed place fails the run."""
    if not attempted:
        reason = "the task did not complete"
        return [_row(p, "skipped", reason=reason) for p in ("place", "home")]
    place = summary["place"]
    if not (sampled.phase == "place").any():
        reason = f"place planning: {place['reason']}"
        _fail(summary, "place", reason)
        return [_row("place", "failed", reason=reason), _row("home", "skipped", reason=reason)]
    row = _timed_row("place", sampled)
    if not place["success"]:
        row.update(status="failed", reason=place["reason"])
        _fail(summary, "place", place["reason"])
    return [row, _timed_row("home", sampled)]


def _fail(summary: dict[str, Any], phase: str, reason: str) -> None:
    """Mark a successful run failed in ``phase`` (a run that already failed keeps its reason)."""
    if summary.get("status") == "success":
        summary.update(status="failed", failure={"phase": phase, "reason": reason})


def _check_lost(
    summary: dict[str, Any], log: Log, sampled: SampledTrajectory, e_rcm: FloatArray
) -> None:
    """Fail the run at the first tick whose slip shows the instrument left the hand."""
    lost = np.flatnonzero(log.slip_m > LOST_SLIP_M)
    if not lost.size or summary["status"] != "success":
        return
    k = int(lost[0])
    phase = str(sampled.phase[k])
    reason = (
        f"instrument lost from the hand at t = {sampled.t[k]:.3f} s: slip "
        f"{log.slip_m[k]:.3f} m > {LOST_SLIP_M} m (e_rcm {e_rcm[k]:.2e} m)"
    )
    _fail(summary, phase, reason)
    for row in summary["phases"]:
        if row["name"] == phase and row["status"] == "success":
            row.update(status="failed", reason=reason)
            break


def _slip_summary(
    summary: dict[str, Any], grasp: GraspResult, log: Log, sampled: SampledTrajectory
) -> None:
    """Slip figures of the whole run (grasp, then every tick the hand held the instrument)."""
    g = summary["grasp"]
    held = np.isfinite(log.slip_m)
    g["slip_max_m_in_grasp"] = grasp.slip_max_m
    g["slip_max_m"] = max(grasp.slip_max_m, float(log.slip_m[held].max(initial=0.0)))
    g["slip_max_rad"] = max(grasp.slip_max_rad, float(log.slip_rad[held].max(initial=0.0)))
    in_port = np.isin(sampled.phase, RCM_PHASES) & held
    g["slip_in_port_range_m"] = float(np.ptp(log.slip_m[in_port])) if in_port.any() else None
    g["slip_max_m_per_phase"] = {
        name: float(log.slip_m[(sampled.phase == name) & held].max())
        for name in dict.fromkeys(sampled.phase[held].tolist())
    }


def _empty_timeseries(run_dir: Path) -> list[str]:
    """Write a time series with the physics columns and no rows; return the columns."""
    empty = SampledTrajectory(
        t=np.zeros(0),
        segment=np.zeros(0, dtype=np.int64),
        phase=np.zeros(0, dtype=np.str_),
        q=np.zeros((0, 7)),
        qd=np.zeros((0, 7)),
        qdd=np.zeros((0, 7)),
    )
    truth = GroundTruth(
        tip=np.zeros((0, 3)),
        axis=np.zeros((0, 3)),
        flange=np.zeros((0, 3)),
        R_WT=np.zeros((0, 3, 3)),
    )
    names = ("tip_error", "e_rcm", "e_y", "e_z", "e_s", "wall_force", "manipulability")
    metrics = _Namespace({name: np.zeros(0) for name in names})
    extra = {
        name: np.zeros(0)
        for name in (
            "slip_m",
            "slip_rad",
            *(f"tau{j + 1}" for j in range(7)),
            "q_error_max",
            "rcm_correction",
            "wall_active",
            "rim_force",
        )
    }
    return _write_timeseries(
        run_dir, empty, truth, np.zeros(3), np.zeros((0, 3)), metrics, extra=extra
    )


class _Namespace:
    """Attribute access to a dict (the metrics of an empty time series)."""

    def __init__(self, values: dict[str, FloatArray]) -> None:
        self.__dict__.update(values)


__all__ = ["INSTRUMENT", "PhysicsOptions", "run_physics"]
