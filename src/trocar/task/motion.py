"""How the physics phases move the arm: a planned trajectory tracked on the world, and measurements.

- :func:`measure_tool`: the tool-in-hand transform ``X_EI`` from the tracker and the arm's joints.
- :func:`arm_controller`: computed torque with the held instrument as payload.
- :func:`planned_tips`: the planned tip of every sample of a trajectory (the ``tip_ref`` column).
- :func:`follow`: sample a trajectory at the control period and track it through the tick loop
  (:func:`~trocar.sim.loop.run_loop` with a :class:`~trocar.sim.controllers.JointTracker`), with the
  run's monitors, optionally RCM-corrected.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.rcm_loop import RcmGains, RcmLoop, RcmLoopOptions
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose, translation
from trocar.geometry.so3 import rot_z
from trocar.kinematics import fk
from trocar.planning.trajectory import SampledTrajectory, Trajectory
from trocar.rcm.pivot import PortSetup
from trocar.results.metrics import RCM_PHASES
from trocar.robots import instrument
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import Command, LoopResult, run_loop
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD, World
from trocar.task.context import PhysicsContext


def tip_frame(roll: float = 0.0) -> FloatArray:
    """The tip frame T in the instrument body frame (4, 4): at the tip, turned by ``roll``.

    ``z_T`` is the shaft (the body's z). For a straight instrument the roll of T about the shaft
    is a convention the planner is free to choose: it decides where around the shaft the hand
    (and so the arm) sits while the tip follows its path.
    """
    X = translation(instrument.P_IT)
    X[:3, :3] = rot_z(roll)
    return X


def measure_tool(world: World) -> FloatArray:
    """``X_EI`` from the tracker and the arm's own kinematics (flange ``X_WB fk(q)``)."""
    X_WE = np.asarray(world.scene.X_WB) @ fk(world.q)
    return invert_pose(X_WE) @ world.tracker_pose(world.scene.instrument_name)


def arm_controller(X_EI: FloatArray | None) -> ComputedTorqueController:
    """Computed torque with the instrument as payload at its measured pose (None: no payload)."""
    dynamics = ArmDynamicsModel()
    if X_EI is not None:
        dynamics.hold_instrument(X_EI)
    return ComputedTorqueController(dynamics)


def planned_tips(
    trajectory: Trajectory, sampled: SampledTrajectory, setup: PortSetup
) -> FloatArray:
    """Planned tip in the world per sample: the tool motion where there is one, else fk of q."""
    X_WT = setup.X_WB @ fk(sampled.q) @ setup.X_ET
    tips = X_WT[:, :3, 3].copy()
    starts = trajectory.start_times
    for k, segment in enumerate(trajectory.segments):
        mask = sampled.segment == k
        planned = segment.planned_tip_F(sampled.t[mask] - starts[k]) if mask.any() else None
        if planned is not None:
            tips[mask] = planned @ setup.X_WF[:3, :3].T + setup.X_WF[:3, 3]
    return tips


def configurations(trajectory: Trajectory, sampled: SampledTrajectory) -> FloatArray:
    """Global configuration signs (n, 3) of each sample: its segment's path, else the last one."""
    gc = np.zeros((sampled.t.size, 3))
    last = np.zeros(3)
    for k, segment in enumerate(trajectory.segments):
        if segment.path is not None:
            last = np.asarray(segment.path.gc, dtype=np.float64)
        gc[sampled.segment == k] = last
    return gc


#: Slip beyond which the instrument counts as lost from the hand [m].
LOST_SLIP_M = 0.05


class LostInstrument:
    """Stops the tick loop when the slip shows that the instrument has left the hand."""

    name = "instrument_lost"

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """A reason once ``slip_m`` exceeds :data:`LOST_SLIP_M` (NaN, not held: never)."""
        if sample.slip_m > LOST_SLIP_M:
            return f"slip {sample.slip_m:.3f} m > {LOST_SLIP_M} m"
        return None


def follow(
    ctx: PhysicsContext,
    trajectory: Trajectory,
    *,
    payload: bool = True,
    setup: PortSetup | None = None,
    rcm: bool = False,
    hand: npt.ArrayLike | None = None,
    sampled: SampledTrajectory | None = None,
    loop: RcmLoop | None = None,
) -> LoopResult:
    """Track ``trajectory`` on the context's world, from where the arm is.

    Args:
        ctx: The run's context (its world, monitors, measured ``X_EI`` and roll).
        trajectory: The plan (starting where the arm is, to its tracking error).
        payload: Whether the controller's model carries the instrument at ``ctx.X_EI``.
        setup: The port and tool-in-hand transform the plan was made with: gives the planned
            tip of every tick and the RCM loop's geometry (None: no planned tip).
        rcm: Whether the adaptive RCM loop runs in the samples of
            :data:`~trocar.results.metrics.RCM_PHASES` (with ``setup``; it corrects the
            reference unless ``ctx.options.rcm_loop`` is off, and logs in any case).
        hand: Hand targets (4,) or per sample (n, 4) [rad]; default the last commanded ones.
        sampled: ``trajectory`` sampled at the control period, if the caller has it already.
        loop: The RCM loop to run (with ``rcm``), e.g. one a later phase goes on with; default a
            new one for ``setup``.

    Returns:
        The loop's log and stop.
    """
    sampled = trajectory.sample(CONTROL_PERIOD) if sampled is None else sampled
    world = ctx.world
    tips = None if setup is None else planned_tips(trajectory, sampled, setup)
    constrained = np.isin(sampled.phase, RCM_PHASES) if rcm else None
    reference = JointReference.from_sampled(
        sampled,
        hand=world.hand_targets if hand is None else hand,
        tip_ref=tips,
        gc=configurations(trajectory, sampled) if rcm else None,
        constrained=constrained,
    )
    if rcm and setup is not None and loop is None:
        loop = RcmLoop(
            X_WB=setup.X_WB,
            X_ET=setup.X_ET,
            fulcrum=setup.X_WF[:3, 3],
            options=rcm_loop_options(ctx, setup),
            X_TM=invert_pose(tip_frame(ctx.roll)),
        )
    tracker = JointTracker(
        reference,
        arm_controller(ctx.X_EI if payload else None),
        rcm=loop if rcm and setup is not None else None,
        tip=tip_frame(ctx.roll),
    )
    monitors = (LostInstrument(), *ctx.options.monitors)
    result = run_loop(world, tracker, reference.n, monitors=monitors)
    if loop is not None and loop.fulcrum_source != "known":
        ctx.fulcrum_estimate = loop.fulcrum
    return result


def rcm_loop_options(ctx: PhysicsContext, setup: PortSetup) -> RcmLoopOptions:
    """The RCM loop's options of the run: on or off, and its trocar point (``[rcm_loop]``)."""
    spec = ctx.scenario.rcm_loop
    source: Literal["known", "estimated", "wall_force"] = "known"
    if spec.estimate_fulcrum:
        source = "wall_force" if spec.method == "wall_force" else "estimated"
    return RcmLoopOptions(
        gains=RcmGains(ki=spec.ki),
        tool_bandwidth=spec.tool_bandwidth,
        enabled=ctx.options.rcm_loop,
        fulcrum_source=source,
        wall_normal=tuple(float(v) for v in setup.X_WF[:3, 2]),  # type: ignore[arg-type]
        wall_stiffness=ctx.scenario.wall.stiffness,
        smoothing_s=spec.smoothing_s,
        error_source=spec.error_source,
        tool_filter=spec.tool_filter,
        tool_noise_floor=(
            (spec.tool_noise_floor_m, spec.tool_noise_floor_rad)
            if spec.tool_noise_floor_m > 0.0 and spec.tool_noise_floor_rad > 0.0
            else None
        ),
        tool_creep=(
            (spec.tool_creep_m_s, spec.tool_creep_rad_s)
            if spec.tool_creep_m_s > 0.0 and spec.tool_creep_rad_s > 0.0
            else None
        ),
    )


__all__ = [
    "LOST_SLIP_M",
    "LostInstrument",
    "arm_controller",
    "configurations",
    "follow",
    "measure_tool",
    "planned_tips",
    "rcm_loop_options",
    "tip_frame",
]
