"""The tick loop of the physics mode: a sampled joint plan tracked on the world, with a log.

:func:`execute` runs one :class:`~trocar.planning.trajectory.SampledTrajectory` at the 1 ms
control period: each tick the abdominal wall pushes (and refreshes the kinematics), the state is
logged (with the normal force of the instrument's contacts with the phantom, the port rim), the
adaptive RCM loop corrects the joint reference in the samples of
:data:`~trocar.task.metrics.RCM_PHASES`, computed torque tracks it and the hand servos hold their
targets. Row ``k`` of the log is the state *before* the command of tick ``k``, with the wall force
computed from that state.

Slip (:func:`~trocar.sim.grasp.slip`) is logged while the hand holds the instrument and is NaN
once it lets go (``holding`` False).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.rcm_loop import RcmGains, RcmLoop
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import translation
from trocar.geometry.so3 import rot_z
from trocar.kinematics import arm_angle
from trocar.planning.pivot_task import TaskPlan
from trocar.planning.trajectory import SampledTrajectory
from trocar.rcm.pivot import PortSetup
from trocar.robots import instrument
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.grasp import palm_instrument, slip
from trocar.sim.wall import AbdominalWall
from trocar.sim.world import World
from trocar.task.metrics import RCM_PHASES

#: The body of the abdomen phantom (its wall and the port openings), whose contact with the
#: instrument is logged as the rim force.
PHANTOM_BODY = "phantom"
#: RCM loop gains on the torque-controlled arm: integral only (crossover ~10 rad/s, a quarter of
#: the arm's ~40 rad/s tracking bandwidth). Measured on rp3b (seed 0): the loop's defaults
#: (kp 0.2, ki 40/s) diverge in the first 0.1 s of the insertion; any proportional path (kp 0.1)
#: feeds the 100 Hz updates straight into the ~16 Hz wobble of the instrument in the compliant
#: grasp while the arm is near its elbow singularity at the start of the insertion; ki 20/s with
#: kp 0 lost the instrument there (before the grip pairs of ``trocar.robots.scene``), ki 10/s is
#: stable and ki 5/s doubles the pivoting error.
RCM_GAINS = RcmGains(kp=0.0, ki=10.0, max_correction=0.005)
#: Lever of the loop's correction [m]: with the default 0.02 m a 1 mm error at the start of the
#: insertion (tip 0.05 m above the port) turned the tool by 0.05 rad and swung the flange 25 mm.
RCM_LEVER = 0.1
#: Bandwidth of the loop's measured tool-in-hand estimate [rad/s] (0: off): the estimate follows
#: what is left of the instrument's motion in the hand (the grip's elastic give as the load turns
#: with the pivot), the integral removes the rest. A fifth of the arm's ~40 rad/s tracking
#: bandwidth. Measured (seed 0), pivoting RCM mean / max and still mean [um]: rp3b 0.104 / 0.62 /
#: 0.15 at 4 rad/s, 0.056 / 0.32 / 0.049 at 8, 0.041 / 0.22 / 0.026 at 12; port_F2 1.68 / 6.9 /
#: 2.2 at 4, 0.92 / 5.0 / 1.0 at 8, 0.74 / 5.3 / 0.75 at 12. An integral of 20/s instead of 10/s
#: swung the shaft 3 mm off the port at the start of port_F2's insertion.
RCM_TOOL_BANDWIDTH = 8.0
#: Largest speed of that estimate, (tip [m/s], rotation [rad/s]).
RCM_TOOL_RATE = (0.01, 0.05)


def tip_frame(roll: float = 0.0) -> FloatArray:
    """The tip frame T in the instrument body frame (4, 4): at the tip, turned by ``roll``.

    ``z_T`` is the shaft (the body's z). For a straight instrument the roll of T about the shaft
    is a convention the planner is free to choose: it decides where around the shaft the hand
    (and so the arm) sits while the tip follows its path.
    """
    X = translation(instrument.P_IT)
    X[:3, :3] = rot_z(roll)
    return X


@dataclass(frozen=True, slots=True)
class Log:
    """Per-tick log of an execution (rows = ticks); see the module docstring."""

    q: FloatArray
    qd: FloatArray
    tau: FloatArray
    tip: FloatArray
    axis: FloatArray
    R_WT: FloatArray
    flange: FloatArray
    wall_force: FloatArray
    wall_active: npt.NDArray[np.bool_]
    rim_force: FloatArray
    slip_m: FloatArray
    slip_rad: FloatArray
    q_error: FloatArray
    rcm_correction: FloatArray
    tick_s: FloatArray
    wall_s: float
    warnings: int
    saturated_ticks: int
    ik_failures: int

    def __add__(self, other: Log) -> Log:
        """This log followed by ``other`` (times and counters added)."""
        values: dict[str, Any] = {}
        for field in fields(self):
            a, b = getattr(self, field.name), getattr(other, field.name)
            values[field.name] = np.concatenate([a, b]) if isinstance(a, np.ndarray) else a + b
        return Log(**values)


def sample_configurations(plan: TaskPlan, sampled: SampledTrajectory) -> FloatArray:
    """Global configuration signs (n, 3) of each sample: its segment's path, else the last one."""
    gc = np.zeros((sampled.t.size, 3))
    last = np.zeros(3)
    for k, segment in enumerate(plan.trajectory.segments):
        if segment.path is not None:
            last = np.asarray(segment.path.gc, dtype=np.float64)
        gc[sampled.segment == k] = last
    return gc


def execute(
    world: World,
    sampled: SampledTrajectory,
    controller: ComputedTorqueController,
    wall: AbdominalWall,
    *,
    name: str,
    X_HI0: FloatArray,
    setup: PortSetup,
    gc: FloatArray | None = None,
    rcm_loop: bool = True,
    tip: FloatArray | None = None,
    hand: FloatArray | None = None,
    holding: npt.NDArray[np.bool_] | None = None,
) -> Log:
    """Track the sampled plan on the world with the wall and (optionally) the RCM loop.

    Args:
        world: The physics world (the arm wherever the plan starts).
        sampled: The plan at the control period.
        controller: The arm controller (reset here; its model's hand posture is kept current).
        wall: The abdominal wall, applied every tick and released at the end.
        name: The instrument's body name.
        X_HI0: The grasp transform slip is measured against (4, 4).
        setup: The port and tool-in-hand transform the plan was made with (the RCM loop's).
        gc: Global configuration signs per sample (n, 3); the RCM loop runs in the samples of
            :data:`RCM_PHASES` whose row is non-zero. Default: none (no loop).
        rcm_loop: Whether the loop corrects the reference (False: it only logs).
        tip: The tip frame in the instrument frame the plan's ``X_ET`` was made with (4, 4)
            (the loop measures the tool with it); default :func:`tip_frame` ``(0)``.
        hand: Hand servo targets per sample (n, 4) [rad]; default: hold the current targets.
        holding: Whether the hand holds the instrument per sample (n,); slip is NaN where not.
            Default: all.

    Returns:
        The log.
    """
    d = world.data
    assert d is not None
    n = sampled.t.size
    dynamics = controller.dynamics
    assert isinstance(dynamics, ArmDynamicsModel)
    controller.reset()
    hand_cmd = np.tile(world.hand_targets, (n, 1)) if hand is None else hand
    held = np.ones(n, dtype=np.bool_) if holding is None else holding
    configurations = np.zeros((n, 3)) if gc is None else gc
    I_T = tip_frame() if tip is None else tip
    loop = RcmLoop(
        X_WB=setup.X_WB,
        X_ET=setup.X_ET,
        fulcrum=setup.X_WF[:3, 3],
        gains=RCM_GAINS,
        enabled=rcm_loop,
        lever=RCM_LEVER,
        tool_bandwidth=RCM_TOOL_BANDWIDTH,
        tool_rate=RCM_TOOL_RATE,
        hold_offset=True,
    )
    psi = arm_angle(sampled.q) if n else np.zeros(0)
    constrained = np.isin(sampled.phase, RCM_PHASES) & np.any(configurations != 0.0, axis=1)
    body, phantom = world.model.body(name).id, world.model.body(PHANTOM_BODY).id
    tip_site, axis, flange = world.scene.tip_site, world.scene.axis_site, world.scene.flange_site
    logs = {key: np.zeros((n, 7)) for key in ("q", "qd", "tau")}
    vec = {key: np.zeros((n, 3)) for key in ("tip", "axis", "flange", "corr")}
    R_WT = np.zeros((n, 3, 3))
    scalars = {key: np.zeros(n) for key in ("wall", "rim", "slip_m", "slip_rad", "qerr", "tick")}
    active = np.zeros(n, dtype=np.bool_)
    warnings0 = world.mujoco_warnings
    ik_failures = 0
    looping = False
    start = time.perf_counter()
    for k in range(n):
        force = wall.apply(d)  # also refreshes the kinematics of the current state
        q, qd = world.q, world.qd
        R = d.site_xmat[axis].reshape(3, 3)
        vec["tip"][k] = d.site_xpos[tip_site]
        vec["axis"][k] = R[:, 2]
        R_WT[k] = R
        vec["flange"][k] = d.site_xpos[flange]
        scalars["wall"][k] = force.magnitude
        scalars["rim"][k] = world.contact_force(body, phantom)
        active[k] = force.active
        if held[k]:
            scalars["slip_m"][k], scalars["slip_rad"][k] = slip(X_HI0, palm_instrument(world, body))
        else:
            scalars["slip_m"][k] = scalars["slip_rad"][k] = np.nan
        tick0 = time.perf_counter_ns()
        q_ref = sampled.q[k]
        if constrained[k]:
            if not looping:
                loop.reset()
                looping = True
            X_WI = world.tracker_pose(name)
            step = loop.step(
                q_ref,
                psi=float(psi[k]),
                gc=configurations[k],
                axis_point=X_WI[:3, 3],
                axis_direction=X_WI[:3, 2],
                tool_pose=X_WI @ I_T,
                q_measured=q,
            )
            ik_failures += int(not step.success)
            q_ref = step.q
            vec["corr"][k] = step.correction
        else:
            looping = False
        dynamics.set_hand_qpos(world.hand_qpos)
        out = controller.update(q, qd, q_ref, sampled.qd[k], sampled.qdd[k])
        scalars["tick"][k] = (time.perf_counter_ns() - tick0) * 1e-9
        world.step(out.tau, hand_cmd[k])
        logs["q"][k], logs["qd"][k], logs["tau"][k] = q, qd, world.tau
        scalars["qerr"][k] = float(np.abs(out.error).max())
    wall.release(d)
    return Log(
        q=logs["q"],
        qd=logs["qd"],
        tau=logs["tau"],
        tip=vec["tip"],
        axis=vec["axis"],
        R_WT=R_WT,
        flange=vec["flange"],
        wall_force=scalars["wall"],
        wall_active=active,
        rim_force=scalars["rim"],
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


__all__ = ["Log", "execute", "sample_configurations", "tip_frame"]
