"""Physics mode of the main job: the task run on the MuJoCo world with torque control.

Sequence (one :class:`~trocar.sim.world.World` seeded by the scenario, 1 ms control period):

1. ``home``: the arm is reset at ``scenario.motion.start_q`` (hand open, instruments at rest).
2. ``pick``: a joint move to the pregrasp of ``instrument_1`` planned from its ground-truth pose
   (:func:`~trocar.planning.grasp.plan_top_down_grasp`), then the grasp executor
   (:func:`~trocar.sim.grasp.execute_grasp`: descend, close to force, force-closure check, lift,
   hold). The executor resets the world at the pregrasp it starts from (a jump of the arm by its
   tracking error, well under 1e-4 rad; the clock restarts). A failed grasp ends the run here.
3. The tool-in-hand transform is *measured*: ``X_ET = (X_WB fk(q))^-1 X_WI T(P_IT)`` with ``X_WI``
   from the tracker, the instrument body's z the shaft and the tip at ``instrument.P_IT``; the
   controller's payload is set to the instrument's mass at its measured centre of mass.
4. The pivot task (approach, insertion, pivot, still, pivot_reverse, still, retraction) is planned
   by :func:`~trocar.planning.pivot_task.plan_pivot_task` with that ``X_ET`` from the current arm
   configuration and executed tick by tick with computed torque; the hand servos hold the targets
   the grasp ended with; the abdominal wall (:class:`~trocar.sim.wall.AbdominalWall`) pushes every
   tick; the adaptive RCM loop (:class:`~trocar.control.rcm_loop.RcmLoop`, 100 Hz, tracker pose)
   corrects the joint reference during the RCM phases unless switched off: it re-measures the
   tool-in-hand transform from the tracker and the arm's joints every update (an alpha-beta
   estimate, :data:`RCM_TOOL_BANDWIDTH`), re-solves the IK with it, and an integral on the
   measured shaft-to-fulcrum error removes the rest.
5. ``place`` and ``home`` (put the instrument back, return to the start) are not run yet: they
   are listed as skipped with the reason.

Logged per tick (row ``k`` is the state *before* the command of tick ``k``, with the wall force
computed from that state): the kinematic mode's columns, measured (``q``, ``qd`` from the joints,
``tip``/``axis`` from the instrument's sites, ``flange`` from the flange site, ``fulcrum`` from the
scene's ``fulcrum_<port>`` site, ``tip_ref`` from the plan), with ``wall_force`` the magnitude the
wall model applied, plus ``slip_m``/``slip_rad`` (instrument pose in the palm frame against the
one at the end of closing), ``tau1..tau7`` (applied torques) and ``q_error_max`` (largest joint
tracking error against the corrected reference).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.rcm_loop import RcmGains, RcmLoop
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose, translation
from trocar.kinematics import arm_angle, fk
from trocar.planning.grasp import GraspPlan, plan_top_down_grasp
from trocar.planning.pivot_task import TaskPlan, plan_pivot_task
from trocar.planning.trajectory import SampledTrajectory, Trajectory, joint_move, still
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import PortSetup
from trocar.robots import bh282, iiwa14, instrument
from trocar.scenario import Scenario
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.grasp import GraspResult, execute_grasp
from trocar.sim.kinematic import GroundTruth
from trocar.sim.wall import AbdominalWall
from trocar.sim.world import CONTROL_PERIOD, World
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
#: Fraction of the joint speed limits of the move from home to the pregrasp.
PICK_SPEED_FRACTION = 0.2
#: Settling time appended to the move from home to the pregrasp [s].
PICK_SETTLE_S = 0.3
#: Settling time above the port before the tool is measured again [s].
TRANSPORT_SETTLE_S = 0.5
#: RCM loop gains on the torque-controlled arm: integral only (crossover ~10 rad/s, a quarter of
#: the arm's ~40 rad/s tracking bandwidth). Measured on rp3b (seed 0): the loop's defaults
#: (kp 0.2, ki 40/s) diverge in the first 0.1 s of the insertion; any proportional path (kp 0.1)
#: feeds the 100 Hz updates straight into the ~16 Hz wobble of the instrument in the compliant
#: grasp while the arm is near its elbow singularity at the start of the insertion (the shaft
#: oscillated 2 mm, joints 0.02 rad); ki 20/s with kp 0 loses the instrument there, ki 10/s is
#: stable (a gain margin of about 2) and ki 5/s doubles the pivoting error.
RCM_GAINS = RcmGains(kp=0.0, ki=10.0, max_correction=0.005)
#: Lever of the loop's correction [m]: with the default 0.02 m a 1 mm error at the start of the
#: insertion (tip 0.05 m above the port) turned the tool by 0.05 rad and swung the flange 25 mm.
RCM_LEVER = 0.1
#: Bandwidth of the loop's measured tool-in-hand estimate [rad/s] (0: off). The instrument creeps
#: in the hand all through the task (on rp3b 10 mm and 0.15 rad over the 25 s in the port); the
#: integral alone chases that ramp into its clamp (the correction saturated at 5 mm in the
#: pivot), the estimate follows it. Measured pivoting RCM mean / max with ki 10/s: 2.3 / 10 um at
#: 4 rad/s, 2.0 / 11 um at 6 rad/s (with 0.05 mm in the insertion); the estimate alone (no
#: integral) 31 / 54 um.
RCM_TOOL_BANDWIDTH = 4.0
#: Largest speed of that estimate, (tip [m/s], rotation [rad/s]) (the creep: ~0.5 mm/s, 0.01 rad/s).
RCM_TOOL_RATE = (0.01, 0.05)
#: Lead of that estimate [s] (see :class:`~trocar.control.rcm_loop.RcmLoop`).
RCM_TOOL_LEAD = 0.0
#: The tip frame in the instrument body frame.
_I_T = translation(instrument.P_IT)
#: Slip beyond which the instrument counts as lost from the hand [m].
LOST_SLIP_M = 0.05
#: Why the phases after the retraction are not run.
NOT_RUN_REASON = "not implemented in physics mode yet: the run stops after the retraction"


@dataclass(frozen=True, slots=True)
class PhysicsOptions:
    """Options of a physics run.

    Attributes:
        rcm_loop: Whether the adaptive RCM loop corrects the reference (False: it only logs).
            On by default. Off, the instrument's creep in the hand is not compensated: on rp3b
            the shaft drifts ~6 mm off the trocar point during the insertion, meets the rim and
            the instrument is pushed out of the hand (the run fails in the insertion).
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


@dataclass(frozen=True, slots=True)
class _Log:
    """Per-tick log of the task execution (rows = ticks)."""

    q: FloatArray
    qd: FloatArray
    tau: FloatArray
    tip: FloatArray
    axis: FloatArray
    R_WT: FloatArray
    flange: FloatArray
    wall_force: FloatArray
    wall_active: npt.NDArray[np.bool_]
    slip_m: FloatArray
    slip_rad: FloatArray
    q_error: FloatArray
    rcm_correction: FloatArray
    tick_s: FloatArray
    wall_s: float
    warnings: int
    saturated_ticks: int
    ik_failures: int


def _slip(X0: FloatArray, X: FloatArray) -> tuple[float, float]:
    """Position [m] and rotation [rad] of ``X`` relative to ``X0``."""
    dp = float(np.linalg.norm(X[:3, 3] - X0[:3, 3]))
    cos = (np.trace(X0[:3, :3].T @ X[:3, :3]) - 1.0) / 2.0
    return dp, float(np.arccos(np.clip(cos, -1.0, 1.0)))


class _Probe:
    """Reads poses of bodies and sites from the world's simulation data (no mujoco import)."""

    def __init__(self, world: World) -> None:
        m = world.model
        self.world = world
        self.palm = int(m.body(bh282.PALM_BODY).id)
        self.body = int(m.body(INSTRUMENT).id)
        self.tip = int(world.scene.tip_site)
        self.axis = int(world.scene.axis_site)
        self.flange = int(world.scene.flange_site)
        self.hand_u = np.array([m.actuator(n).id for n in bh282.ACTUATOR_NAMES])

    def body_pose(self, body: int) -> FloatArray:
        d = self.world.data
        assert d is not None
        X = np.eye(4)
        X[:3, :3] = d.xmat[body].reshape(3, 3)
        X[:3, 3] = d.xpos[body]
        return X

    def X_HI(self) -> FloatArray:
        """Instrument body pose in the palm frame (current kinematics)."""
        return invert_pose(self.body_pose(self.palm)) @ self.body_pose(self.body)

    def hand_ctrl(self) -> FloatArray:
        """The hand servo targets last commanded (4,) [rad]."""
        d = self.world.data
        assert d is not None
        return np.array(d.ctrl[self.hand_u])


def _move_to(world: World, q_goal: FloatArray) -> None:
    """Joint move from the current configuration to ``q_goal`` (hand open), then settle."""
    speed = PICK_SPEED_FRACTION * np.asarray(iiwa14.QD_MAX)
    seg = joint_move("pick", world.q, q_goal, joint_speed=speed, joint_acceleration=2.0 * speed)
    controller = ComputedTorqueController(ArmDynamicsModel())
    model = controller.dynamics
    assert isinstance(model, ArmDynamicsModel)
    zero = np.zeros(iiwa14.N_JOINTS)
    for t in np.arange(0.0, seg.duration + PICK_SETTLE_S, CONTROL_PERIOD):
        qr, qdr, qddr = (a[0] for a in seg.sample(np.array([min(t, seg.duration)])))
        if t > seg.duration:
            qdr, qddr = zero, zero
        model.set_hand_qpos(world.hand_qpos)
        world.step(controller.update(world.q, world.qd, qr, qdr, qddr).tau)


def _configurations(plan: TaskPlan, sampled: SampledTrajectory) -> FloatArray:
    """Global configuration signs (n, 3) of each sample: its segment's path, else the last one."""
    gc = np.zeros((sampled.t.size, 3))
    last = np.zeros(3)
    for k, segment in enumerate(plan.trajectory.segments):
        if segment.path is not None:
            last = np.asarray(segment.path.gc, dtype=np.float64)
        gc[sampled.segment == k] = last
    return gc


def _execute(
    world: World,
    probe: _Probe,
    sampled: SampledTrajectory,
    gc: FloatArray,
    setup: PortSetup,
    controller: ComputedTorqueController,
    wall: AbdominalWall,
    X_HI0: FloatArray,
    options: PhysicsOptions,
) -> _Log:
    """Track the sampled plan on the world with the wall and (optionally) the RCM loop.

    The RCM loop runs in the samples of :data:`RCM_PHASES` whose ``gc`` is known (non-zero).
    """
    d = world.data
    assert d is not None
    n = sampled.t.size
    dynamics = controller.dynamics
    assert isinstance(dynamics, ArmDynamicsModel)
    controller.reset()
    hand = probe.hand_ctrl()
    loop = RcmLoop(
        X_WB=setup.X_WB,
        X_ET=setup.X_ET,
        fulcrum=setup.X_WF[:3, 3],
        gains=RCM_GAINS,
        enabled=options.rcm_loop,
        lever=RCM_LEVER,
        tool_bandwidth=RCM_TOOL_BANDWIDTH,
        tool_rate=RCM_TOOL_RATE,
        tool_lead=RCM_TOOL_LEAD,
    )
    psi = arm_angle(sampled.q) if n else np.zeros(0)
    constrained = np.isin(sampled.phase, RCM_PHASES) & np.any(gc != 0.0, axis=1)
    logs = {name: np.zeros((n, 7)) for name in ("q", "qd", "tau")}
    vec = {name: np.zeros((n, 3)) for name in ("tip", "axis", "flange", "corr")}
    R_WT = np.zeros((n, 3, 3))
    scalars = {name: np.zeros(n) for name in ("wall", "slip_m", "slip_rad", "qerr", "tick")}
    active = np.zeros(n, dtype=np.bool_)
    warnings0 = world.mujoco_warnings
    ik_failures = 0
    looping = False
    start = time.perf_counter()
    for k in range(n):
        force = wall.apply(d)  # also refreshes the kinematics of the current state
        q, qd = world.q, world.qd
        R = d.site_xmat[probe.axis].reshape(3, 3)
        vec["tip"][k] = d.site_xpos[probe.tip]
        vec["axis"][k] = R[:, 2]
        R_WT[k] = R
        vec["flange"][k] = d.site_xpos[probe.flange]
        scalars["wall"][k] = force.magnitude
        active[k] = force.active
        scalars["slip_m"][k], scalars["slip_rad"][k] = _slip(X_HI0, probe.X_HI())
        tick0 = time.perf_counter_ns()
        q_ref = sampled.q[k]
        if constrained[k]:
            if not looping:
                loop.reset()
                looping = True
            X_WI = world.tracker_pose(INSTRUMENT)
            step = loop.step(
                q_ref,
                psi=float(psi[k]),
                gc=gc[k],
                axis_point=X_WI[:3, 3],
                axis_direction=X_WI[:3, 2],
                tool_pose=X_WI @ _I_T,
                q_measured=q,
            )
            ik_failures += int(not step.success)
            q_ref = step.q
            vec["corr"][k] = step.correction
        dynamics.set_hand_qpos(world.hand_qpos)
        out = controller.update(q, qd, q_ref, sampled.qd[k], sampled.qdd[k])
        scalars["tick"][k] = (time.perf_counter_ns() - tick0) * 1e-9
        world.step(out.tau, hand)
        logs["q"][k], logs["qd"][k], logs["tau"][k] = q, qd, world.tau
        scalars["qerr"][k] = float(np.abs(out.error).max())
    wall.release(d)
    return _Log(
        q=logs["q"],
        qd=logs["qd"],
        tau=logs["tau"],
        tip=vec["tip"],
        axis=vec["axis"],
        R_WT=R_WT,
        flange=vec["flange"],
        wall_force=scalars["wall"],
        wall_active=active,
        slip_m=scalars["slip_m"],
        slip_rad=scalars["slip_rad"],
        q_error=scalars["qerr"],
        rcm_correction=np.linalg.norm(vec["corr"], axis=1),
        tick_s=scalars["tick"],
        wall_s=time.perf_counter() - start,
        warnings=world.mujoco_warnings - warnings0,
        saturated_ticks=controller.saturated_ticks,
        ik_failures=ik_failures,
    )


def _grasp_summary(result: GraspResult) -> dict[str, Any]:
    return {
        "success": result.success,
        "reason": result.reason,
        "epsilon": result.epsilon,
        "force_closure": result.force_closure,
        "finger_forces_n": result.finger_forces,
        "contacts": int(result.contacts.positions.shape[0]),
        "slip_max_m": result.slip_max_m,
        "slip_max_rad": result.slip_max_rad,
        "lifted_height_m": result.lifted_height_m,
        "duration_s": float(result.t[-1]) if result.t.size else 0.0,
        "mujoco_warnings": result.mujoco_warnings,
    }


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


def _empty_timeseries(run_dir: Path) -> list[str]:
    """Write a time series with the kinematic columns and no rows; return the columns."""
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
    metrics = {name: np.zeros(0) for name in ("tip_error", "e_rcm", "e_y", "e_z", "e_s")}
    metrics.update(wall_force=np.zeros(0), manipulability=np.zeros(0))
    extra = {name: np.zeros(0) for name in _extra_names()}
    return _write_timeseries(
        run_dir, empty, truth, np.zeros(3), np.zeros((0, 3)), _Namespace(metrics), extra=extra
    )


def _extra_names() -> list[str]:
    return [
        "slip_m",
        "slip_rad",
        *(f"tau{j + 1}" for j in range(7)),
        "q_error_max",
        "rcm_correction",
        "wall_active",
    ]


class _Namespace:
    """Attribute access to a dict (the metrics of an empty time series)."""

    def __init__(self, values: dict[str, FloatArray]) -> None:
        self.__dict__.update(values)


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
        ``summary``, with the kinematic mode's keys plus ``grasp``, ``mujoco_warnings``,
        ``controller_tick_p50_s``, ``controller_tick_p99_s``, ``real_time_factor``, ``rcm_loop``.
    """
    o = options or PhysicsOptions()
    wall_start = time.perf_counter()
    summary["rcm_loop"] = "on" if o.rcm_loop else "off"
    summary["phase_in_progress"] = "home"
    world = World(seed=scenario.seed, instrument_name=INSTRUMENT)
    probe = _Probe(world)
    start_q = np.asarray(scenario.motion.start_q, dtype=np.float64)
    world.reset(start_q)
    rows = [_row("home", "success")]

    summary["phase_in_progress"] = "pick"
    X_WI = world.tracker_pose(INSTRUMENT)
    X_WI[:3, 3] += np.asarray(o.grasp_pose_error)
    if o.grasp_jitter_m > 0.0:
        jitter = np.random.default_rng(scenario.seed).normal(0.0, o.grasp_jitter_m, 2)
        X_WI[:2, 3] += jitter
        summary["grasp_jitter_offset_m"] = [float(v) for v in jitter]
    grasp_plan: GraspPlan = plan_top_down_grasp(X_WI)
    t_pick = 0.0
    if grasp_plan.success:
        _move_to(world, grasp_plan.q[0])
        t_pick = world.time
        warnings_pick = world.mujoco_warnings
        grasp = execute_grasp(world, grasp_plan, name=INSTRUMENT)
        summary["grasp"] = _grasp_summary(grasp)
        summary["grasp"]["tactile_n"] = [float(v) for v in grasp.tactile]
        reason = grasp.reason
    else:
        warnings_pick, reason = 0, f"grasp planning: {grasp_plan.reason}"
        summary["grasp"] = {"success": False, "reason": reason, "epsilon": 0.0}
    grasp_ok = grasp_plan.success and not reason
    pick_time = t_pick + (float(grasp.t[-1]) if grasp_plan.success and grasp.t.size else 0.0)
    rows.append(_row("pick", "success" if grasp_ok else "failed", pick_time, reason))
    later = (
        "transport",
        "approach",
        "insertion",
        "pivot",
        "still",
        "pivot_reverse",
        "still",
        "retraction",
    )
    if not grasp_ok:
        rows += [_row(p, "skipped", reason="the grasp failed") for p in later]
        rows += [_row(p, "skipped", reason="the grasp failed") for p in ("place", "home")]
        summary.update(
            status="failed",
            failure={"phase": "pick", "reason": f"grasp failed: {reason}"},
            phases=rows,
            mujoco_warnings=warnings_pick
            + (summary["grasp"].get("mujoco_warnings", 0) if grasp_plan.success else 0),
            wall_time_s=time.perf_counter() - wall_start,
            columns=_empty_timeseries(run_dir),
        )
        summary.pop("phase_in_progress", None)
        world.close()
        write_json(run_dir / "summary.json", summary)
        return summary

    # Transport: plan the task with the tool-in-hand transform measured after the grasp and run
    # its approach (a joint-space move to above the port) with the RCM loop off.
    X_ET, X_EI = _measure_tool(world)
    dynamics = ArmDynamicsModel()
    dynamics.set_payload(instrument.MASS, p_EC=X_EI[:3, :3] @ instrument.P_I_COM + X_EI[:3, 3])
    controller = ComputedTorqueController(dynamics)
    summary["X_ET_after_grasp"] = X_ET
    summary["X_ET_scenario"] = scenario.instrument.X_ET
    limits = task_limits(scenario)
    motion = ToolMotion(scenario.path, roll=scenario.roll, name="pivot")
    wall = AbdominalWall(
        world.model,
        instrument=INSTRUMENT,
        X_WF=scenario.port.X_WF,
        stiffness=scenario.wall.stiffness,
    )
    summary["phase_in_progress"] = "transport"
    setup1 = PortSetup(X_WF=scenario.port.X_WF, X_WB=world.scene.X_WB, X_ET=X_ET)
    plan1 = plan_pivot_task(setup1, motion, world.q, limits, scenario.planner.options())
    t_plan1 = sum(p.planning_time_s for p in plan1.phases)
    first = plan1.trajectory.segments[0]
    transport_traj = Trajectory(
        [
            replace(first, phase="transport"),
            still("transport", first.q_end, TRANSPORT_SETTLE_S),
        ]
    )
    sampled1 = transport_traj.sample(CONTROL_PERIOD)
    log1 = _execute(
        world,
        probe,
        sampled1,
        np.zeros((sampled1.t.size, 3)),
        setup1,
        controller,
        wall,
        grasp.X_palm_instrument,
        o,
    )

    # Above the port the hand has settled under the new gravity direction: measure the tool
    # again and plan the task from here (its approach is now a short correction move).
    summary["phase_in_progress"] = "planning"
    X_ET, X_EI = _measure_tool(world)
    dynamics.set_payload(instrument.MASS, p_EC=X_EI[:3, :3] @ instrument.P_I_COM + X_EI[:3, 3])
    summary["X_ET_measured"] = X_ET
    setup = PortSetup(X_WF=scenario.port.X_WF, X_WB=world.scene.X_WB, X_ET=X_ET)
    plan = plan_pivot_task(setup, motion, world.q, limits, scenario.planner.options())
    sampled2 = plan.trajectory.sample(CONTROL_PERIOD)
    summary["phase_in_progress"] = "execution"
    log2 = _execute(
        world,
        probe,
        sampled2,
        _configurations(plan, sampled2),
        setup,
        controller,
        wall,
        grasp.X_palm_instrument,
        o,
    )
    warnings = warnings_pick + grasp.mujoco_warnings + log1.warnings + log2.warnings

    summary["phase_in_progress"] = "writing"
    offset = float(sampled1.t[-1]) + CONTROL_PERIOD if sampled1.t.size else 0.0
    sampled = SampledTrajectory(
        t=np.concatenate([sampled1.t, sampled2.t + offset]),
        segment=np.concatenate([np.full(sampled1.t.size, -1), sampled2.segment]),
        phase=np.concatenate([sampled1.phase, sampled2.phase]),
        q=np.concatenate([log1.q, log2.q]),
        qd=np.concatenate([log1.qd, log2.qd]),
        qdd=np.concatenate([sampled1.qdd, sampled2.qdd]),
    )
    log = _concat(log1, log2)
    fulcrum = true_fulcrum(world.scene, scenario)
    truth = GroundTruth(tip=log.tip, axis=log.axis, flange=log.flange, R_WT=log.R_WT)
    tip_ref = np.concatenate(
        [
            _planned_tips(transport_traj, sampled1, setup1),
            _planned_tips(plan.trajectory, sampled2, setup),
        ]
    )
    metrics = measure(scenario, log.q, truth, fulcrum, tip_ref)
    metrics = replace(metrics, wall_force=log.wall_force)  # what the wall model applied
    extra: dict[str, Any] = {"slip_m": log.slip_m, "slip_rad": log.slip_rad}
    for j in range(7):
        extra[f"tau{j + 1}"] = log.tau[:, j]
    extra.update(
        q_error_max=log.q_error,
        rcm_correction=log.rcm_correction,
        wall_active=log.wall_active.astype(np.float64),
    )
    columns = _write_timeseries(run_dir, sampled, truth, fulcrum, tip_ref, metrics, extra=extra)
    results = _results(plan, sampled, metrics, limits, scenario, time.perf_counter() - wall_start)
    for row in results["phases"]:
        if row["start_s"] is not None:
            row["start_s"] += offset
    transport = _row("transport", "success", offset)
    transport.update(
        planning_time_s=t_plan1,
        start_s=0.0,
        samples=int(sampled1.t.size),
        note="joint-space move from the lift pose to above the port (no collision planning), "
        "then the tool is measured again and the task re-planned",
    )
    results["phases"] = [
        *rows,
        transport,
        *results["phases"],
        _row("place", "skipped", reason=NOT_RUN_REASON),
        _row("home", "skipped", reason=NOT_RUN_REASON),
    ]
    summary.update(results)
    lost = np.flatnonzero(log.slip_m > LOST_SLIP_M)
    if lost.size and summary["status"] == "success":
        k = int(lost[0])
        reason = (
            f"instrument lost from the hand at t = {sampled.t[k]:.3f} s: slip "
            f"{log.slip_m[k]:.3f} m > {LOST_SLIP_M} m (e_rcm {metrics.e_rcm[k]:.2e} m)"
        )
        summary.update(status="failed", failure={"phase": str(sampled.phase[k]), "reason": reason})
        for row in summary["phases"]:
            if row["name"] == str(sampled.phase[k]) and row["status"] == "success":
                row.update(status="failed", reason=reason)
                break
    summary["grasp"]["slip_max_m_in_grasp"] = grasp.slip_max_m
    summary["grasp"]["slip_max_m"] = max(grasp.slip_max_m, float(log.slip_m.max()))
    summary["grasp"]["slip_max_rad"] = max(grasp.slip_max_rad, float(log.slip_rad.max()))
    in_port = np.isin(sampled.phase, RCM_PHASES)
    summary["grasp"]["slip_in_port_range_m"] = (
        float(np.ptp(log.slip_m[in_port])) if in_port.any() else None
    )
    tick = log.tick_s
    summary.update(
        columns=columns,
        mujoco_warnings=warnings,
        controller_tick_p50_s=float(np.percentile(tick, 50)),
        controller_tick_p99_s=float(np.percentile(tick, 99)),
        real_time_factor=sampled.t.size * CONTROL_PERIOD / log.wall_s,
        real_time_factor_note="simulated over wall time of the transport and task execution, "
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


def _measure_tool(world: World) -> tuple[FloatArray, FloatArray]:
    """``(X_ET, X_EI)`` from the tracker and the arm's own kinematics (flange ``X_WB fk(q)``)."""
    X_WE = np.asarray(world.scene.X_WB) @ fk(world.q)
    X_EI = invert_pose(X_WE) @ world.tracker_pose(INSTRUMENT)
    return X_EI @ translation(instrument.P_IT), X_EI


def _concat(a: _Log, b: _Log) -> _Log:
    """Two logs one after the other (times and counters added)."""
    arrays = {
        name: np.concatenate([getattr(a, name), getattr(b, name)])
        for name in (
            "q",
            "qd",
            "tau",
            "tip",
            "axis",
            "R_WT",
            "flange",
            "wall_force",
            "wall_active",
            "slip_m",
            "slip_rad",
            "q_error",
            "rcm_correction",
            "tick_s",
        )
    }
    return _Log(
        **arrays,
        wall_s=a.wall_s + b.wall_s,
        warnings=a.warnings + b.warnings,
        saturated_ticks=a.saturated_ticks + b.saturated_ticks,
        ik_failures=a.ik_failures + b.ik_failures,
    )


__all__ = ["INSTRUMENT", "PhysicsOptions", "run_physics"]
