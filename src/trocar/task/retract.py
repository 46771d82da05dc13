"""What a physics run does after a safety trip: hold, then retract the instrument along its shaft.

:func:`retract` runs one tick loop, the ``safety_retraction`` row of the run:

1. **hold** for :data:`HOLD_S`: the tool stays at its depth at the trip (outside the port the joint
   reference is the measured joints at the trip, at rest); in the port its pivot point already
   yields to the wall force (below), so that a push or a patient still moving after the trip is
   not resisted by the wall;
2. **retract**: the tool keeps its orientation at the trip (the *measured* shaft direction ``d``,
   from the arm's joints and the measured tool in hand) and its tip moves back along ``d``,

       p_T(t) = c(t) + s(t) d,

   from the depth ``s0`` past the pivot point ``c`` to :data:`CLEARANCE_M` outside it, on a
   trapezoidal profile at ``safety.retract_speed`` (0.1 m/s^2 ramps). The pivot point starts as
   the point of the shaft nearest the estimated trocar point (the RCM loop's estimate when it
   tracks the trocar point, else the registered port), and **yields to the wall force**:
   ``c <- c + (T / tau) P f / lambda`` every tick (``P = I - d d^T``, ``f`` the measured force of
   the wall on the shaft, ``lambda`` the wall stiffness, ``tau`` = :data:`YIELD_TAU_S`): since the
   wall pulls the shaft toward the true trocar point with ``f = lambda (O_F - crossing)``, the
   pivot follows a patient who moves and the wall force decays instead of building up. A trip
   outside the port (no RCM phase, or the tip not past the wall plane) only holds;
3. then, if ``safety.go_home`` and the tip is out, the arm carries the instrument home on a
   collision-free path of the free-space planner (:func:`~trocar.task.freespace.go_to`, the
   ``safety_home`` row); where the planner finds none, or the tip is not out, it stays where it
   is (the task stops there). The ``abort`` block's ``after`` says which (``home``,
   ``stopped``).

Each tick's reference is the analytic IK of the tool pose (the arm angle and configuration of the
trip), tracked by computed torque with the instrument as payload. A
:class:`RetractionWatch` records the largest RCM error (to the true trocar point) and wall force
of the retraction and stops it on a NaN; it stops as well when the instrument has left the hand
(a push too strong for the grasp), and the retraction has then failed.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose, make_pose
from trocar.kinematics import arm_angle, fk, ik_configuration
from trocar.planning.trajectory import still
from trocar.rcm.metrics import rcm_error
from trocar.results.metrics import RCM_PHASES
from trocar.sim.loop import Command, Monitor, run_loop
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD
from trocar.task.context import PhysicsContext
from trocar.task.freespace import go_to
from trocar.task.motion import LostInstrument, arm_controller, tip_frame
from trocar.task.phase import outcome
from trocar.task.record import PhaseOutcome
from trocar.task.safety import SAFETY, Trip, tip_depth, true_fulcrum

#: The rows of the run record.
RETRACTION = "safety_retraction"
HOME = "safety_home"
#: Time held still before the retraction [s].
HOLD_S = 0.1
#: How far outside the pivot point the tip ends [m].
CLEARANCE_M = 0.02
#: Acceleration of the retraction profile [m/s^2].
ACCELERATION = 0.1
#: Time constant with which the pivot point yields to the wall force [s]. Measured on the 20 N push
#: of ``trocar bench faults`` (rp3b, seeds 0, 1, 4, the grasp locked on 5 ms contacts): largest
#: wall force 1.97, 2.24 and 2.02 N with 0.05 s (above the 2 N limit in two), 2.05 N (seed 1)
#: with 0.02 s, 1.61, 1.88 and 1.59 N with 0.01 s (1.28, 1.45 and 1.28 N once the locks held
#: that push instead of letting go at 0.3 N and 0.1 N m).
YIELD_TAU_S = 0.01
#: Time the arm is let settle at the end [s].
SETTLE_S = 0.1


def depth_profile(s0: float, s1: float, speed: float, t: float) -> float:
    """Trapezoidal motion from ``s0`` to ``s1`` [m] at ``speed`` [m/s]: position at ``t`` [s]."""
    distance = abs(s1 - s0)
    if distance == 0.0:
        return s1
    t_ramp = min(speed / ACCELERATION, np.sqrt(distance / ACCELERATION))
    v = ACCELERATION * t_ramp
    cruise = max(distance - ACCELERATION * t_ramp**2, 0.0) / v
    if t <= t_ramp:
        x = 0.5 * ACCELERATION * t * t
    elif t <= t_ramp + cruise:
        x = 0.5 * ACCELERATION * t_ramp**2 + v * (t - t_ramp)
    else:
        u = min(t - t_ramp - cruise, t_ramp)
        x = 0.5 * ACCELERATION * t_ramp**2 + v * cruise + v * u - 0.5 * ACCELERATION * u * u
    return float(s0 + np.sign(s1 - s0) * min(x, distance))


def profile_duration(s0: float, s1: float, speed: float) -> float:
    """Duration of :func:`depth_profile` [s]."""
    distance = abs(s1 - s0)
    t_ramp = min(speed / ACCELERATION, np.sqrt(distance / ACCELERATION))
    v = ACCELERATION * t_ramp
    return float(
        2.0 * t_ramp + (max(distance - ACCELERATION * t_ramp**2, 0.0) / v if v > 0 else 0.0)
    )


class RetractionController:
    """Hold, then move the tip out along the measured shaft (see the module docstring)."""

    def __init__(
        self,
        ctx: PhysicsContext,
        sample: WorldSample,
        *,
        estimate: FloatArray,
        speed: float,
        in_port: bool = True,
    ) -> None:
        """Measure the tool at the trip and set up the profile."""
        self.X_WB = np.asarray(ctx.world.scene.X_WB)
        X_ET = (np.eye(4) if ctx.X_EI is None else ctx.X_EI) @ tip_frame(ctx.roll)
        self._X_TE = invert_pose(X_ET)
        q0 = np.asarray(sample.q)
        X_WT = self.X_WB @ fk(q0) @ X_ET
        self.R = X_WT[:3, :3].copy()
        self.d = self.R[:, 2].copy()
        tip = X_WT[:3, 3]
        self.c = tip + float((estimate - tip) @ self.d) * self.d
        self.s0 = float((tip - self.c) @ self.d)
        # Outside the port (a trip in free space) the arm only holds.
        self.s1 = min(self.s0, -CLEARANCE_M) if in_port else self.s0
        # In the port the pivot yields to the wall from the first tick, the hold included.
        self.yielding = in_port
        self.speed = speed
        self.stiffness = ctx.scenario.wall.stiffness
        self.psi = float(arm_angle(q0))
        self.gc = np.where(q0[[1, 3, 5]] >= 0.0, 1.0, -1.0)
        self.hold = round(HOLD_S / CONTROL_PERIOD)
        move = profile_duration(self.s0, self.s1, speed)
        settle = round(SETTLE_S / CONTROL_PERIOD)
        self.ticks = self.hold + int(np.ceil(move / CONTROL_PERIOD)) + settle
        self.controller = arm_controller(ctx.X_EI)
        self.controller.reset()
        self.hand = ctx.world.hand_targets
        self._q_ref = q0.copy()
        self.ik_failures = 0

    def command(self, k: int, sample: WorldSample) -> Command:
        """The command of tick ``k``."""
        start = time.perf_counter_ns()
        q_prev = self._q_ref
        ik_failed = False
        if self.yielding or k >= self.hold:
            P = np.eye(3) - np.outer(self.d, self.d)
            if self.stiffness > 0.0:
                gain = CONTROL_PERIOD / YIELD_TAU_S
                self.c = self.c + gain * (P @ sample.wall_force_vec) / self.stiffness
            s = depth_profile(self.s0, self.s1, self.speed, max(k - self.hold, 0) * CONTROL_PERIOD)
            X_WT = make_pose(self.R, self.c + s * self.d)
            q = ik_configuration(invert_pose(self.X_WB) @ X_WT @ self._X_TE, self.psi, self.gc)
            if np.all(np.isfinite(q)):
                self._q_ref = np.asarray(q)
            else:
                ik_failed = True
                self.ik_failures += 1
        moving = k > self.hold or (self.yielding and k > 0)
        qd_ref = (self._q_ref - q_prev) / CONTROL_PERIOD if moving else np.zeros(7)
        out = self.controller.update(sample.q, sample.qd, self._q_ref, qd_ref, np.zeros(7))
        tip_ref = (
            self.c
            + depth_profile(self.s0, self.s1, self.speed, max(k - self.hold, 0) * CONTROL_PERIOD)
            * self.d
        )
        return Command(
            tau=out.tau,
            hand=self.hand,
            phase=RETRACTION,
            q_ref=self._q_ref.copy(),
            tip_ref=tip_ref,
            q_error_max=float(np.abs(out.error).max()),
            saturated=out.any_saturated,
            ik_failed=ik_failed,
            tick_s=(time.perf_counter_ns() - start) * 1e-9,
        )


class RetractionWatch:
    """Records the largest RCM error and wall force of the retraction; stops on a NaN."""

    name = "retraction_watch"

    def __init__(self, fulcrum: FloatArray, normal: FloatArray) -> None:
        """Start with zero maxima."""
        self.fulcrum, self.normal = fulcrum, normal
        self.e_rcm_max = 0.0
        self.wall_force_max = 0.0
        self.last: WorldSample | None = None

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """Update the maxima (the RCM error only while the tip is past the wall plane)."""
        self.last = sample
        if not (np.all(np.isfinite(sample.q)) and np.all(np.isfinite(sample.tip))):
            return "NaN in the state"
        if tip_depth(self.fulcrum, self.normal, sample) > 0.0:
            e = float(rcm_error(true_fulcrum(self.fulcrum, sample), sample.tip, sample.axis))
            self.e_rcm_max = max(self.e_rcm_max, e)
        self.wall_force_max = max(self.wall_force_max, sample.wall_force)
        return None


def retract(
    ctx: PhysicsContext, trip: Trip, sample: WorldSample, *, fulcrum: FloatArray
) -> tuple[tuple[PhaseOutcome, PhaseOutcome | None], dict[str, object]]:
    """Run the retraction after ``trip`` (on ``sample``), then maybe go home.

    Returns its rows (the retraction, the move home if there was one) and the ``abort`` block.

    Args:
        ctx: The run's context (its world, measured tool in hand, roll, RCM loop estimate).
        trip: What tripped.
        sample: The sample it tripped on.
        fulcrum: The true trocar point at rest (3,) [m] in W.
    """
    X_WF = ctx.scenario.port.X_WF if ctx.setup is None else ctx.setup.X_WF
    normal = np.asarray(X_WF[:3, 2])
    estimate = np.asarray(X_WF[:3, 3]) if ctx.fulcrum_estimate is None else ctx.fulcrum_estimate
    in_port = trip.phase in RCM_PHASES and tip_depth(np.asarray(fulcrum), normal, sample) > 0.0
    controller = RetractionController(
        ctx, sample, estimate=estimate, speed=ctx.scenario.safety.retract_speed, in_port=in_port
    )
    watch = RetractionWatch(np.asarray(fulcrum), normal)
    others = tuple(m for m in ctx.options.monitors if m.name != SAFETY)
    monitors: tuple[Monitor, ...] = (watch, LostInstrument(), *others)
    result = run_loop(ctx.world, controller, controller.ticks, monitors=monitors)
    out = tip_depth(np.asarray(fulcrum), normal, ctx.world.sense()) < 0.0
    status = "success" if result.stop is None and out else "failed"
    reason = (
        ""
        if status == "success"
        else (result.stop.reason if result.stop is not None else "the tip is still in the port")
    )
    row = outcome(RETRACTION, result.log, status=status, reason=reason)  # type: ignore[arg-type]
    after, home_row = "stopped", None
    if out and status == "success" and ctx.scenario.safety.go_home:
        home_row = go_home(ctx)
        after = "home" if home_row.ok else "stopped"
    block: dict[str, object] = {
        "phase": trip.phase,
        "time_s": trip.time_s,
        "monitor": trip.monitor,
        "value": trip.value,
        "limit": trip.limit,
        "e_rcm_m": None if not np.isfinite(trip.e_rcm_m) else trip.e_rcm_m,
        "wall_force_n": trip.wall_force_n,
        "retraction_status": status,
        "retraction_duration_s": result.log.n * CONTROL_PERIOD,
        "retraction_e_rcm_max_m": watch.e_rcm_max,
        "retraction_wall_force_max_n": watch.wall_force_max,
        "tip_out": bool(out),
        "after": after,
        "home_reason": None if home_row is None or home_row.ok else home_row.reason,
    }
    return (row, home_row), block


def go_home(ctx: PhysicsContext) -> PhaseOutcome:
    """Carry the instrument home on a planned free-space path (the ``safety_home`` row)."""
    home = np.asarray(ctx.scenario.motion.start_q, dtype=np.float64)
    options = ctx.options
    ctx.options = replace(options, monitors=tuple(m for m in options.monitors if m.name != SAFETY))
    try:
        went = go_to(ctx, HOME, home, held=True, where="home", then=[still(HOME, home, SETTLE_S)])
    finally:
        ctx.options = options
    return outcome(
        HOME,
        went.log,
        status=went.status,
        reason=went.reason,
        planning_time_s=went.move.plan.planning_time_s,
    )


__all__ = ["RETRACTION", "RetractionController", "RetractionWatch", "depth_profile", "retract"]
