"""Execute a top-down grasp in physics: approach, close to force, check, lift and hold.

Phases, all at the 1 ms control period with the computed-torque arm controller:

1. ``descend``: from the pregrasp (where the arm is) to the grasp pose, fingers pre-shaped
   by their position servos to ``preshape`` flex: the fingertips come down just outside the
   handle's side faces (see :data:`PRESHAPE`), so that they cannot land on a neighbour lying
   close to it.
2. ``close``: the tactile force loops (:class:`~trocar.control.fingers.FingerForceControl`) drive
   each finger to its target normal force; fingers 1 and 2 press one side face, finger 3 the
   other, so the targets are (f/2, f/2, f) and the side forces balance. Closing ends when every
   force is within ``force_tolerance`` of its target for ``settle_s``, or at ``close_timeout_s``.
3. The contacts between hand and instrument are read from MjData, the grasp quality computed
   (Ferrari-Canny epsilon, force closure), the grasp transform ``X_HI`` measured, and the
   controller's payload set (instrument mass at its centre of mass in the flange frame).
4. ``lift`` to the lift pose, then ``hold`` for ``hold_s``; the force loops keep running.

Slip, logged every tick from the end of closing: with ``X_HI(t)`` the instrument pose in the palm
frame, ``slip_m = |p_HI(t) - p_HI(t0)|`` [m] and ``slip_rad = angle(R_HI(t0)^T R_HI(t))`` [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.control.computed_torque import ComputedTorqueController
from trocar.control.fingers import FingerForceControl, finger_forces
from trocar.control.grasp_quality import grasp_quality
from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import invert_pose
from trocar.planning.grasp import GraspPlan
from trocar.planning.trajectory import SampledTrajectory, Trajectory, joint_move, still
from trocar.robots import bh282, iiwa14
from trocar.sim.controllers import JointReference, JointTracker
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.loop import Command, Monitor, Stop, TickLog, empty_log, run_loop
from trocar.sim.sample import WorldSample, slip
from trocar.sim.world import CONTROL_PERIOD, World

#: Settling time at the end of each arm move of the grasp [s].
MOVE_SETTLE_S = 0.3
#: Default flex of the descent [rad]. The pads' inner tip corners are then 68 mm from the palm
#: axis (18 mm outside the handle's side faces, 0.05 m) and the fingers' outer faces reach at most
#: 0.09 m from it at the height of the handle tops (which the neighbours share); at 0.6 rad they
#: reached 0.12 m below that height, and with a neighbour turned toward the handle (placement
#: jitter) fingers 1 and 2 came down on the neighbour's top, counted its force as their contact
#: and finger 3 pushed the instrument onto it (no force closure). The price: a grasp planned more
#: than 18 mm beside the handle's centre line (55 mm at 0.6 rad) puts a fingertip on the handle's
#: own top; the pose estimates that plan it are within 1.5 mm.
PRESHAPE = 0.9


@dataclass(frozen=True, slots=True)
class GraspOptions:
    """Targets and timing of the grasp execution.

    Attributes:
        force: Target normal force of finger 3 [N]; fingers 1 and 2 get half each.
        preshape: Flex of the fingers during the descent [rad].
        force_tolerance: Settled when every |f_ref - f| is below this [N].
        settle_s: Time the forces must stay settled [s].
        close_timeout_s: Longest closing phase [s].
        hold_s: Hold after the lift [s].
        speed_fraction: Fraction of the iiwa joint speed limits used by the moves.
        max_slip_m: Largest slip still counted as a held grasp [m].
        min_force: Smallest finger force that counts as a contact at the end of closing [N].
    """

    force: float = 8.0
    preshape: float = PRESHAPE
    force_tolerance: float = 0.5
    settle_s: float = 0.2
    close_timeout_s: float = 2.0
    hold_s: float = 1.0
    speed_fraction: float = 0.2
    max_slip_m: float = 0.01
    min_force: float = 1.0


@dataclass(frozen=True, slots=True)
class GraspContacts:
    """Contacts between hand and instrument, in the world frame.

    Attributes:
        positions: Contact points (n, 3) [m].
        frames: Contact frames (n, 3, 3): row 0 the normal pointing into the instrument.
        friction: Sliding friction coefficients (n,).
        forces: Normal forces (n,) [N].
        hand_geoms: Name of the hand geom of each contact.
    """

    positions: FloatArray
    frames: FloatArray
    friction: FloatArray
    forces: FloatArray
    hand_geoms: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class GraspResult:
    """Outcome and log of a grasp; one log row per control tick from the start of the descent.

    Attributes:
        success: Whether the instrument was lifted and held with slip <= ``max_slip_m``.
        reason: Why not ("" on success).
        epsilon: Ferrari-Canny epsilon of the contacts after closing [N] (l1, 0 if none).
        force_closure: Whether those contacts are force closure.
        contacts: The contacts after closing.
        finger_forces: Tactile force per finger after closing (3,) [N].
        tactile: The 96 tactile cells after closing [N] (``bh282.TACTILE_SENSORS`` order).
        slip_max_m: Largest slip position after closing [m].
        slip_max_rad: Largest slip rotation after closing [rad].
        lifted_height_m: Rise of the instrument's origin from the end of closing to the end [m].
        X_palm_instrument: Grasp transform ``X_HI`` measured after closing (4, 4) [m].
        t: Tick times (n,) [s].
        phase: Phase name of each tick (n,).
        forces: Tactile force per finger (n, 3) [N].
        slip_m: Slip position (n,) [m], NaN before the end of closing.
        slip_rad: Slip rotation (n,) [rad], NaN before the end of closing.
        q_error: Largest joint tracking error per tick (n,) [rad].
        mujoco_warnings: MuJoCo warnings counted during the grasp.
        log: The tick log of the grasp (:mod:`trocar.sim.loop`), to be joined with the task's.
        stop: The stop of a monitor that ended the grasp early (None otherwise).
    """

    success: bool
    reason: str
    epsilon: float
    force_closure: bool
    contacts: GraspContacts
    finger_forces: FloatArray
    tactile: FloatArray
    slip_max_m: float
    slip_max_rad: float
    lifted_height_m: float
    X_palm_instrument: FloatArray
    t: FloatArray
    phase: npt.NDArray[np.str_]
    forces: FloatArray
    slip_m: FloatArray
    slip_rad: FloatArray
    q_error: FloatArray
    mujoco_warnings: int
    log: TickLog
    stop: Stop | None = None


def hand_instrument_contacts(world: World, name: str) -> GraspContacts:
    """Contacts between any hand geom and the instrument ``name`` in the world's current state.

    MuJoCo's contact frame has the normal (row 0) pointing from ``geom1`` to ``geom2``; it is
    flipped where the instrument is ``geom1`` so that it points into the instrument.
    """
    m, d = world.model, _data(world)
    target = m.body(name).id
    hand_root = m.body(bh282.MOUNT_BODY).id
    hand = {b for b in range(m.nbody) if m.body_rootid[b] == m.body_rootid[hand_root]}
    hand = {b for b in hand if m.body(b).name.startswith("bh_")}
    rows: list[tuple[FloatArray, FloatArray, float, float, str]] = []
    wrench = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
        if {b1, b2} & {target} and ({b1, b2} - {target}) <= hand and b1 != b2:
            mujoco.mj_contactForce(m, d, i, wrench)
            frame = c.frame.reshape(3, 3).copy()
            hand_geom = int(c.geom1) if b2 == target else int(c.geom2)
            if b1 == target:
                frame[0] = -frame[0]
            rows.append(
                (
                    c.pos.copy(),
                    frame,
                    float(c.friction[0]),
                    float(wrench[0]),
                    m.geom(hand_geom).name,
                )
            )
    if not rows:
        return GraspContacts(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0), np.zeros(0), ())
    return GraspContacts(
        positions=np.array([r[0] for r in rows]),
        frames=np.array([r[1] for r in rows]),
        friction=np.array([r[2] for r in rows]),
        forces=np.array([r[3] for r in rows]),
        hand_geoms=tuple(r[4] for r in rows),
    )


def _data(world: World) -> mujoco.MjData:
    if world.data is None:
        raise TrocarError("the world is closed")
    return world.data


def palm_instrument(world: World, body: int | str) -> FloatArray:
    """The grasp transform ``X_HI``: the instrument body's pose in the palm frame (4, 4) [m]."""
    return invert_pose(world.body_pose(bh282.PALM_BODY)) @ world.body_pose(body)


class _FingerLoop:
    """The tactile force loops of the three fingers, as a hand command from each sample.

    Fingers 1 and 2 close under force control until they touch, then hold their references
    (zero error) as the anchors that finger 3, force controlled throughout, squeezes the
    instrument against. Force control on all three would leave the lateral position and the yaw of
    the free instrument without stiffness, and the loops fight (measured: +-2 N oscillation, no
    settling in 2 s).
    """

    def __init__(self, options: GraspOptions) -> None:
        self.options = options
        self.fingers = FingerForceControl()
        self.target = np.array([0.5, 0.5, 1.0]) * options.force
        self.anchored = np.zeros(3, dtype=np.bool_)
        flex = np.full(3, options.preshape)
        self.state = self.fingers.initial_state(spread=0.0, flex=flex)
        self.ctrl = np.array([0.0, *flex])

    def reference(self, forces: FloatArray) -> FloatArray:
        self.anchored[:2] |= forces[:2] >= self.options.min_force
        return np.where(self.anchored, forces, self.target)

    def __call__(self, sample: WorldSample) -> FloatArray:
        forces = finger_forces(sample.tactile)
        out = self.fingers.step(self.state, force=forces, reference=self.reference(forces))
        self.state, self.ctrl = out.state, out.ctrl
        return out.ctrl


class _Settled:
    """Ends the closing once every finger force has stayed at its reference for ``settle_s``."""

    name = "settled"

    def __init__(self, fingers: _FingerLoop) -> None:
        self.fingers = fingers
        self.count = 0

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        o = self.fingers.options
        forces = finger_forces(sample.tactile)
        near = np.all(np.abs(self.fingers.reference(forces) - forces) < o.force_tolerance)
        self.count = self.count + 1 if near and self.fingers.anchored[:2].all() else 0
        return "forces settled" if self.count * CONTROL_PERIOD >= o.settle_s else None


def _move(phase: str, q0: FloatArray, q1: FloatArray, o: GraspOptions) -> SampledTrajectory:
    """A joint move at the grasp's speed, then 0.3 s of settling at its end."""
    speed = o.speed_fraction * np.asarray(iiwa14.QD_MAX)
    seg = joint_move(phase, q0, q1, joint_speed=speed, joint_acceleration=2.0 * speed)
    return Trajectory([seg, still(phase, q1, MOVE_SETTLE_S)]).sample(CONTROL_PERIOD)


def _hold(phase: str, q: FloatArray, duration: float) -> SampledTrajectory:
    """Holding ``q`` for ``round(duration / period)`` ticks."""
    n = round(duration / CONTROL_PERIOD)
    t = np.arange(n, dtype=np.float64) * CONTROL_PERIOD
    rest = np.zeros((n, 7))
    return SampledTrajectory(
        t=t,
        segment=np.zeros(n, dtype=np.int64),
        phase=np.array([phase] * n, dtype=np.str_),
        q=np.tile(q, (n, 1)),
        qd=rest,
        qdd=rest,
    )


def execute_grasp(
    world: World,
    plan: GraspPlan,
    *,
    name: str | None = None,
    options: GraspOptions | None = None,
    monitors: tuple[Monitor, ...] = (),
) -> GraspResult:
    """Run the grasp of ``plan`` on the world, from wherever the arm is (normally the pregrasp).

    Every tick runs through :func:`~trocar.sim.loop.run_loop`; the world's clock goes on.

    Args:
        world: The physics world, the arm at (or near) ``plan.q[0]`` and at rest.
        plan: A successful :func:`trocar.planning.grasp.plan_top_down_grasp` result.
        name: Instrument body name; default the world's instrument.
        options: Targets and timing; default :class:`GraspOptions`.
        monitors: Watch every tick (:func:`~trocar.sim.loop.run_loop`); a stop ends the grasp
            (``success`` False, ``stop`` says why).

    Returns:
        The result with its log; an expected failure (no contact, no force closure, a drop) has
        ``success`` False and a reason.
    """
    # The finger loops read the touch cells every tick (the world may skip them otherwise).
    sensing, world.sense_tactile = world.sense_tactile, True
    try:
        return _execute_grasp(world, plan, name, options, monitors)
    finally:
        world.sense_tactile = sensing


def _execute_grasp(
    world: World,
    plan: GraspPlan,
    name: str | None,
    options: GraspOptions | None,
    monitors: tuple[Monitor, ...],
) -> GraspResult:
    o = options or GraspOptions()
    key = world.scene.instrument_name if name is None else name
    body = world.model.body(key).id
    dynamics = ArmDynamicsModel()
    controller = ComputedTorqueController(dynamics)
    fingers = _FingerLoop(o)
    world.hold(None)
    preshape = fingers.ctrl.copy()

    stops: list[Stop] = []

    def track(sampled: SampledTrajectory, *, hand: bool, settle: bool = False) -> TickLog:
        if stops:
            return empty_log()
        reference = JointReference.from_sampled(sampled, hand=preshape)
        tracker = JointTracker(reference, controller, reset=False, hand=fingers if hand else None)
        watch = (_Settled(fingers), *monitors) if settle else monitors
        result = run_loop(world, tracker, reference.n, monitors=watch)
        if result.stop is not None and result.stop.monitor != _Settled.name:
            stops.append(result.stop)
        return result.log

    controller.reset()
    parts = [track(_move("descend", world.q, plan.q[1], o), hand=False)]
    parts.append(track(_hold("close", plan.q[1], o.close_timeout_s), hand=True, settle=True))
    d = _data(world)
    mujoco.mj_kinematics(world.model, d)
    contacts = hand_instrument_contacts(world, key)
    X_HI0 = palm_instrument(world, body)
    z0 = float(d.xpos[body][2])
    closed_cells = world.tactile()
    closed_forces = finger_forces(closed_cells)
    epsilon, closure = 0.0, False
    if contacts.positions.shape[0] > 0:
        com = d.xipos[body]
        quality = grasp_quality(
            contacts.positions, contacts.frames, friction=contacts.friction, center=com, length=0.1
        )
        epsilon, closure = quality.epsilon, quality.force_closure
    reason = f"stopped by {stops[0].monitor}: {stops[0].reason}" if stops else ""
    if not reason and np.any(closed_forces < o.min_force):
        reason = f"no contact: finger forces {np.round(closed_forces, 2).tolist()} N after closing"
    elif not closure:
        reason = f"no force closure: epsilon {epsilon:.3g} with {len(contacts.forces)} contacts"
    if not reason:
        world.hold(X_HI0)
        dynamics.hold_instrument(np.linalg.inv(bh282.X_EH) @ X_HI0)
        parts.append(track(_move("lift", plan.q[1], plan.q[2], o), hand=True))
        parts.append(track(_hold("hold", plan.q[2], o.hold_s), hand=True))
    log = sum(parts[1:], parts[0])
    slip_m = np.asarray(log["slip_m"], dtype=np.float64)
    slip_rad = np.asarray(log["slip_rad"], dtype=np.float64)
    slip_max_m = float(np.nanmax(slip_m, initial=0.0))
    lifted = float(_data(world).xpos[body][2]) - z0
    if not reason and slip_max_m > o.max_slip_m:
        reason = f"instrument dropped: slip {1e3 * slip_max_m:.1f} mm after lift"
    q = np.asarray(log["q"], dtype=np.float64)
    return GraspResult(
        success=not reason,
        reason=reason,
        slip_max_m=slip_max_m,
        slip_max_rad=float(np.nanmax(slip_rad, initial=0.0)),
        lifted_height_m=lifted,
        t=np.asarray(log["t"], dtype=np.float64),
        phase=np.asarray(log["phase"], dtype=np.str_),
        forces=finger_forces(np.asarray(log["tactile"], dtype=np.float64)),
        slip_m=slip_m,
        slip_rad=slip_rad,
        q_error=np.abs(np.asarray(log["q_ref"], dtype=np.float64) - q).max(axis=1),
        mujoco_warnings=log.warnings,
        epsilon=epsilon,
        force_closure=closure,
        contacts=contacts,
        finger_forces=closed_forces,
        tactile=closed_cells,
        X_palm_instrument=X_HI0,
        log=log,
        stop=stops[0] if stops else None,
    )


__all__ = [
    "PRESHAPE",
    "GraspContacts",
    "GraspOptions",
    "GraspResult",
    "execute_grasp",
    "hand_instrument_contacts",
    "palm_instrument",
    "slip",
]
