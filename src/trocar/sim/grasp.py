"""Execute a top-down grasp in physics: approach, close to force, check, lift and hold.

Phases, all at the 1 ms control period with the computed-torque arm controller:

1. ``descend``: from the pregrasp (the world is reset there) to the grasp pose, fingers pre-shaped
   by their position servos to ``preshape`` flex (still clear of the handle).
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
from trocar.geometry.so3 import rotation_distance
from trocar.planning.grasp import GraspPlan
from trocar.planning.trajectory import joint_move
from trocar.robots import bh282, iiwa14
from trocar.sim.dynamics_model import ArmDynamicsModel
from trocar.sim.world import CONTROL_PERIOD, World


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
    preshape: float = 0.6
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
        slip_m: Slip position (n,) [m], 0 before the end of closing.
        slip_rad: Slip rotation (n,) [rad], 0 before the end of closing.
        q_error: Largest joint tracking error per tick (n,) [rad].
        mujoco_warnings: MuJoCo warnings counted during the grasp.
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


def slip(X_HI0: FloatArray, X_HI: FloatArray) -> tuple[float, float]:
    """Slip of the grasp ``X_HI`` against ``X_HI0``: (position [m], rotation angle [rad])."""
    dp = float(np.linalg.norm(X_HI[:3, 3] - X_HI0[:3, 3]))
    return dp, float(rotation_distance(X_HI0[:3, :3], X_HI[:3, :3]))


def palm_instrument(world: World, body: int | str) -> FloatArray:
    """The grasp transform ``X_HI``: the instrument body's pose in the palm frame (4, 4) [m]."""
    return invert_pose(world.body_pose(bh282.PALM_BODY)) @ world.body_pose(body)


def execute_grasp(
    world: World,
    plan: GraspPlan,
    *,
    name: str | None = None,
    options: GraspOptions | None = None,
) -> GraspResult:
    """Run the grasp of ``plan`` on the world (the world is reset to the pregrasp first).

    Args:
        world: The physics world.
        plan: A successful :func:`trocar.planning.grasp.plan_top_down_grasp` result.
        name: Instrument body name; default the world's instrument.
        options: Targets and timing; default :class:`GraspOptions`.

    Returns:
        The result with its log; an expected failure (no contact, no force closure, a drop) has
        ``success`` False and a reason.
    """
    o = options or GraspOptions()
    key = world.scene.instrument_name if name is None else name
    m = world.model
    body = m.body(key).id
    dynamics = ArmDynamicsModel()
    controller = ComputedTorqueController(dynamics)
    fingers = FingerForceControl()
    target = np.array([0.5, 0.5, 1.0]) * o.force
    anchored = np.zeros(3, dtype=np.bool_)

    def reference(forces: FloatArray) -> FloatArray:
        # Fingers 1 and 2 close under force control until they touch, then hold their references
        # (zero error) as the anchors that finger 3, force controlled throughout, squeezes the
        # instrument against. Force control on all three would leave the lateral position and the
        # yaw of the free instrument without stiffness, and the loops fight (measured: +-2 N
        # oscillation, no settling in 2 s).
        anchored[:2] |= forces[:2] >= o.min_force
        return np.where(anchored, forces, target)

    speed = o.speed_fraction * np.asarray(iiwa14.QD_MAX)
    world.reset(plan.q[0])
    warnings0 = world.mujoco_warnings
    log_t: list[float] = []
    log_phase: list[str] = []
    log_f: list[FloatArray] = []
    log_slip: list[tuple[float, float]] = []
    log_err: list[float] = []
    X_HI0: FloatArray | None = None

    def tick(
        phase: str, q_ref: FloatArray, qd_ref: FloatArray, qdd_ref: FloatArray, hand: FloatArray
    ) -> FloatArray:
        dynamics.set_hand_qpos(world.hand_qpos)
        q = world.q
        out = controller.update(q, world.qd, q_ref, qd_ref, qdd_ref)
        world.step(out.tau, hand)
        forces = finger_forces(world.tactile())
        slip_now = (0.0, 0.0)
        if X_HI0 is not None:
            slip_now = slip(X_HI0, palm_instrument(world, body))
        log_t.append(world.time)
        log_phase.append(phase)
        log_f.append(forces)
        log_slip.append(slip_now)
        log_err.append(float(np.abs(q_ref - q).max()))
        return forces

    def move(phase: str, q0: FloatArray, q1: FloatArray, hand_of: object) -> None:
        seg = joint_move(phase, q0, q1, joint_speed=speed, joint_acceleration=2.0 * speed)
        for t in np.arange(0.0, seg.duration + 0.3, CONTROL_PERIOD):
            qr, qdr, qddr = (a[0] for a in seg.sample(np.array([min(t, seg.duration)])))
            if t > seg.duration:
                qdr, qddr = np.zeros(7), np.zeros(7)
            hand = hand_of() if callable(hand_of) else np.asarray(hand_of)
            forces = tick(phase, qr, qdr, qddr, hand)
            if callable(hand_of):
                state[0] = fingers.step(state[0].state, force=forces, reference=reference(forces))

    preshape = np.array([0.0, o.preshape, o.preshape, o.preshape])
    move("descend", plan.q[0], plan.q[1], preshape)
    state = [
        fingers.step(
            fingers.initial_state(spread=0.0, flex=preshape[1:]),
            force=np.zeros(3),
            reference=np.zeros(3),
        )
    ]
    zero = np.zeros(7)
    settled = 0
    forces = np.zeros(3)
    for _ in range(round(o.close_timeout_s / CONTROL_PERIOD)):
        forces = tick("close", plan.q[1], zero, zero, state[0].ctrl)
        state[0] = fingers.step(state[0].state, force=forces, reference=reference(forces))
        settled = (
            settled + 1
            if np.all(np.abs(reference(forces) - forces) < o.force_tolerance) and anchored[:2].all()
            else 0
        )
        if settled * CONTROL_PERIOD >= o.settle_s:
            break
    d = _data(world)
    contacts = hand_instrument_contacts(world, key)
    X_HI0 = palm_instrument(world, body)
    z0 = float(d.xpos[body][2])
    closed_forces = forces.copy()
    closed_cells = world.tactile().copy()
    epsilon, closure = 0.0, False
    if contacts.positions.shape[0] > 0:
        com = d.xipos[body]
        quality = grasp_quality(
            contacts.positions, contacts.frames, friction=contacts.friction, center=com, length=0.1
        )
        epsilon, closure = quality.epsilon, quality.force_closure
    reason = ""
    if np.any(forces < o.min_force):
        reason = f"no contact: finger forces {np.round(forces, 2).tolist()} N after closing"
    elif not closure:
        reason = f"no force closure: epsilon {epsilon:.3g} with {len(contacts.forces)} contacts"
    if not reason:
        dynamics.hold_instrument(np.linalg.inv(bh282.X_EH) @ X_HI0)
        move("lift", plan.q[1], plan.q[2], lambda: state[0].ctrl)
        for _ in range(round(o.hold_s / CONTROL_PERIOD)):
            forces = tick("hold", plan.q[2], zero, zero, state[0].ctrl)
            state[0] = fingers.step(state[0].state, force=forces, reference=reference(forces))
    slips = np.array(log_slip)
    lifted = float(_data(world).xpos[body][2]) - z0
    if not reason and slips[:, 0].max() > o.max_slip_m:
        reason = f"instrument dropped: slip {1e3 * slips[:, 0].max():.1f} mm after lift"
    return GraspResult(
        success=not reason,
        reason=reason,
        slip_max_m=float(slips[:, 0].max()),
        slip_max_rad=float(slips[:, 1].max()),
        lifted_height_m=lifted,
        t=np.array(log_t),
        phase=np.array(log_phase),
        forces=np.array(log_f),
        slip_m=slips[:, 0].copy(),
        slip_rad=slips[:, 1].copy(),
        q_error=np.array(log_err),
        mujoco_warnings=world.mujoco_warnings - warnings0,
        epsilon=epsilon,
        force_closure=closure,
        contacts=contacts,
        finger_forces=closed_forces,
        tactile=closed_cells,
        X_palm_instrument=X_HI0,
    )


__all__ = [
    "GraspContacts",
    "GraspOptions",
    "GraspResult",
    "execute_grasp",
    "hand_instrument_contacts",
    "palm_instrument",
    "slip",
]
