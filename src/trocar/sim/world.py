"""The physics world: the OR scene stepped by MuJoCo at a 1 ms control period.

The arm is driven by its 7 torque motors (``iiwa_motor_1..7``, control range = the iiwa 14 torque
limits) and the hand by its 4 position servos (``bh282.ACTUATOR_NAMES``). The instruments are free
bodies: nothing but contacts ties them to the hand. Each :meth:`World.step` holds the commands for
one control period and advances ``substeps`` physics steps of ``period / substeps`` each.

The hand's motors hold like the real hand's worm drives: once a motor's target has stayed the
same (and its servo unsaturated) for ``bh282.HOLD_TIME``, its tendon and its finger's coupling
lock where they are, without a jump in force (:class:`~trocar.sim.finger_hold.FingerHold`,
checked after every step, released by a new target, a saturated servo, an overload and each
reset).

Determinism: the same construction arguments, ``reset`` state and command sequence give
bit-identical states (MuJoCo is deterministic on one machine). The only randomness is the
tracker noise, drawn from a :class:`numpy.random.Generator` seeded by ``seed``.

Sensor timing: joint positions, velocities and the tracker read the state after the last step;
applied torques are those of the last step; tactile cells are MuJoCo ``touch`` sensors, evaluated
at the start of the last physics step (at most one physics step old).

The touch sensors are evaluated on demand, not in every physics step: MuJoCo's sensor stage is
disabled in the world's model (``mjDSBL_SENSOR``; the scene has no other sensors, and sensors do
not act on the dynamics), and the cells are computed by ``mj_sensorAcc`` when a sense that reads
them (:attr:`World.sense_tactile`) or :meth:`World.tactile` asks, before the next ``mj_step1``.
After a step the contacts, their forces and the sites' poses are still those the step's own
sensor stage would have seen (the integration changes only the state), so the cells have the
same bits as sensors evaluated in the step; a task that reads them only while grasping saves
their cost (96 cells against every contact) in every other tick.

A sense and the step after it split MuJoCo's step in two: :meth:`World.sense` computes the
position and velocity stage of the current state (``mj_step1``: the kinematics the sensors and
the wall need, the contacts and constraints the next step uses) and :meth:`World.step` finishes it
(``mj_step2``: actuation, constraint forces, integration), so that the kinematics are computed
once per tick; together they give the bits of ``mj_step``. Between the two nothing may write the
state (``qpos``, ``qvel``); a step without a sense before it is a whole ``mj_step``. The cameras
and lights are placed for the current state too (a controller that renders the hand's stereo
cameras between a sense and its step sees from where the hand is now).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import NonFiniteError, ShapeError, TrocarError, UnknownNameError
from trocar.geometry.arrays import FloatArray, as_float_array, index_span
from trocar.geometry.se3 import perturb_pose
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.robots import bh282, iiwa14, scene
from trocar.sim.actuation import clip_into
from trocar.sim.finger_hold import FingerHold
from trocar.sim.grip_sense import GripSense
from trocar.sim.sample import WorldSample
from trocar.sim.scene import SceneModel
from trocar.sim.tick_kernels import pose_of_qpos, rim_contact
from trocar.sim.wall import AbdominalWall


def _not_finite(name: str, values: FloatArray, labels: tuple[str, ...], unit: str) -> str:
    """The message for a command with NaN or infinite entries: which ones, and their values."""
    bad = [f"{labels[i]}={float(values[i])}" for i in np.flatnonzero(~np.isfinite(values))]
    return f"{name} must be finite [{unit}], got {', '.join(bad)}"


#: Control period of the arm [s] (the real iiwa's 1 kHz servo rate).
CONTROL_PERIOD = 1e-3
#: Simulated time the instruments are let settle on the table when the world is built [s].
SETTLE_TIME = 0.5
#: Simulated time the open hand's fingers are let settle under gravity at each reset [s].
HAND_SETTLE_TIME = 0.2
ARM_MOTORS = tuple(f"iiwa_motor_{i}" for i in range(1, iiwa14.N_JOINTS + 1))
#: The body of the abdomen phantom (its wall and the port openings), whose contact force with the
#: instrument is sensed as the rim force.
PHANTOM_BODY = "phantom"


@dataclass(frozen=True, slots=True)
class TrackerNoise:
    """Gaussian noise of the optical-tracker stand-in (default: none).

    Attributes:
        position_std: Standard deviation of each position component [m].
        rotation_std: Standard deviation of each rotation-vector component of a left-multiplied
            rotation error ``R_noise = exp([w]x)``, ``w ~ N(0, rotation_std^2 I)`` [rad].
    """

    position_std: float = 0.0
    rotation_std: float = 0.0

    def __post_init__(self) -> None:
        """Reject negative or non-finite deviations."""
        for name in ("position_std", "rotation_std"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise TrocarError(f"tracker {name} must be a finite value >= 0, got {value}")


class Faults(Protocol):
    """Hooks of injected faults (:class:`trocar.sim.faults.FaultInjector`)."""

    def before_sense(self, world: World) -> FloatArray:
        """Act before a sense (move the patient, push); the patient's offset (3,) [m]."""
        ...

    def track(self, t: float, X_true: FloatArray) -> tuple[FloatArray, bool, float]:
        """The tracker's pose of the true ``X_true`` at ``t`` [s], whether it sees, its age [s]."""
        ...

    def torque(self, tau: FloatArray) -> FloatArray:
        """The torques ``tau`` (7,) [N m] as disturbed."""
        ...

    def release(self, world: World) -> None:
        """Undo what the faults changed in the world."""
        ...


class World:
    """Owns the MjModel/MjData of the OR scene for physics.

    Args:
        seed: Seed of the tracker-noise generator.
        tracker_noise: Noise of :meth:`tracker_pose`; default none.
        substeps: Physics steps per control period (the physics step is ``1 ms / substeps``).
        instrument_name: The instrument the task uses (default tracked body).
        sense_tactile: Whether each :meth:`sense` reads the touch cells (:attr:`sense_tactile`).

    Raises:
        TrocarError: ``substeps`` < 1.
        UnknownNameError: ``instrument_name`` is not in the scene.
    """

    def __init__(
        self,
        *,
        seed: int = 0,
        tracker_noise: TrackerNoise | None = None,
        substeps: int = 1,
        instrument_name: str = "instrument_1",
        sense_tactile: bool = True,
    ) -> None:
        """Load the scene, set the physics step and let the instruments settle on the table."""
        if substeps < 1:
            raise TrocarError(f"substeps must be an integer >= 1, got {substeps}")
        self.scene = SceneModel(instrument_name)
        self.model = self.scene.model
        self.model.opt.timestep = CONTROL_PERIOD / substeps
        # The touch cells are evaluated on demand (see the module docstring).
        self._sensors_off = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self.model.opt.disableflags |= self._sensors_off
        #: Whether each sense reads the 96 touch cells; False: the sample's ``tactile`` is NaN
        #: (a task sets it for the ticks whose controller reads them: a grasp's).
        self.sense_tactile = sense_tactile
        self.data: mujoco.MjData | None = mujoco.MjData(self.model)
        #: The fingers' worm-drive hold (checked after every step).
        self.finger_hold = FingerHold(self.model, CONTROL_PERIOD)
        self.substeps = substeps
        self.tracker_noise = tracker_noise or TrackerNoise()
        self._rng = np.random.default_rng(seed)
        m = self.model
        self._arm_q = np.array(self.scene.arm_qpos)
        self._arm_v = np.array([m.joint(n).dofadr[0] for n in iiwa14.JOINT_NAMES])
        self._arm_u = np.array([m.actuator(n).id for n in ARM_MOTORS], dtype=np.intp)
        self._hand_q = np.array([m.joint(n).qposadr[0] for n in bh282.JOINT_NAMES])
        self._hand_u = np.array([m.actuator(n).id for n in bh282.ACTUATOR_NAMES], dtype=np.intp)
        self._hand_range = np.array(m.actuator_ctrlrange[self._hand_u])
        self._tau_max = np.array(m.actuator_ctrlrange[self._arm_u, 1])
        self._tau_min = -self._tau_max
        self._hand_lo = self._hand_range[:, 0].copy()
        self._hand_hi = self._hand_range[:, 1].copy()
        self._tactile = np.array([m.sensor_adr[m.sensor(n).id] for n in bh282.TACTILE_SENSORS])
        self._instrument_q = {
            name: int(m.jnt_qposadr[m.body(name).jntadr[0]]) for name in scene.INSTRUMENT_NAMES
        }
        self._instruments_q = np.concatenate(
            [np.arange(a, a + 7) for a in self._instrument_q.values()]
        )
        self._instrument = int(m.body(self.scene.instrument_name).id)
        self._tracked_q = self._instrument_q[self.scene.instrument_name]
        self._phantom = int(m.body(PHANTOM_BODY).id)
        self._palm = int(m.body(bh282.PALM_BODY).id)
        self._views = _Views(self.data, self)
        # The instrument's and the phantom's geoms, for the rim force: 1 and 2 (else 0), so that a
        # contact of the two has codes multiplying to 2.
        self._rim_code = np.where(m.geom_bodyid == self._instrument, 1, 0) + np.where(
            m.geom_bodyid == self._phantom, 2, 0
        )
        self._elliptic = m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self.wall: AbdominalWall | None = None
        #: Injected faults (:meth:`attach_faults`); None: none.
        self.faults: Faults | None = None
        #: The logs of every tick loop run on this world since its last reset, in order
        #: (``trocar.sim.loop.TickLog``; appended by ``run_loop``, even when it is interrupted).
        self.journal: list[Any] = []
        self._grip: FloatArray | None = None
        self._grip_sense: GripSense | None = None
        # Whether a sense has run mj_step1 on the current state (the step finishes it), and the
        # rim force it read from the contacts of the step before.
        self._primed = False
        self._rim = 0.0
        # The touch cells of the current state's last step, read by a sense (None: not read).
        self._touch: FloatArray | None = None
        self._rest_qpos = self._settled_qpos()
        self.clipped_steps = 0
        self.reset(np.zeros(iiwa14.N_JOINTS))

    def _settled_qpos(self) -> FloatArray:
        # The instruments start 0.5 mm above their resting depth in the table: let them settle once
        # and keep the rested state for every reset.
        d = self._live()
        mujoco.mj_resetData(self.model, d)
        self._settle_with_arm_pinned(SETTLE_TIME)
        return np.array(d.qpos)

    def _settle_with_arm_pinned(self, duration: float) -> None:
        # Step with the arm held at its current pose and at rest (hand servos open). The arm
        # motors cancel the world's own bias forces, so the fingers settle on a static arm rather
        # than a falling one; re-pinning the joints removes what is left.
        d = self._live()
        q = np.array(d.qpos[self._arm_q])
        d.qvel[self._arm_v] = 0.0
        for _ in range(round(duration / self.model.opt.timestep)):
            mujoco.mj_step1(self.model, d)
            d.ctrl[self._arm_u] = d.qfrc_bias[self._arm_v]
            mujoco.mj_step2(self.model, d)
            d.qpos[self._arm_q] = q
            d.qvel[self._arm_v] = 0.0
        d.ctrl[:] = 0.0
        self._primed = False

    def place_instrument(self, name: str, X_WI: npt.ArrayLike) -> FloatArray:
        """Move an instrument's resting pose: put it at ``X_WI`` and let it settle there.

        The settled pose replaces the instrument's rest pose, so this and every later
        :meth:`reset` start with it there (the arm and the other instruments as before). The world
        is then reset with the arm where it was.

        Args:
            name: Instrument body name.
            X_WI: Its pose (4, 4) [m] in W, e.g. the scene's pose turned about world z; it should
                clear the other bodies (it falls and settles from there for :data:`SETTLE_TIME`).

        Returns:
            The settled pose (4, 4) [m].

        Raises:
            UnknownNameError: ``name`` is not an instrument of the scene.
            ShapeError: ``X_WI`` is not a finite 4x4 pose.
        """
        if name not in self._instrument_q:
            allowed = ", ".join(self._instrument_q)
            raise UnknownNameError(f"unknown instrument {name!r}; allowed: {allowed}")
        X = as_float_array(X_WI, "X_WI", trailing=(4, 4)).reshape(4, 4)
        d = self._live()
        arm = np.array(d.qpos[self._arm_q])
        a = self._instrument_q[name]
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self._rest_qpos
        d.qpos[self._arm_q] = arm
        d.qpos[a : a + 3] = X[:3, 3]
        d.qpos[a + 3 : a + 7] = quaternion_from_matrix(X[:3, :3])
        self._settle_with_arm_pinned(SETTLE_TIME)
        self._rest_qpos[a : a + 7] = d.qpos[a : a + 7]
        self.reset(arm)
        return self.body_pose(name)

    def _live(self) -> mujoco.MjData:
        if self.data is None:
            raise TrocarError("the world is closed")
        return self.data

    def reset(self, q: npt.ArrayLike, qd: npt.ArrayLike | None = None) -> None:
        """Reset time, warnings and state: arm at ``(q, qd)``, hand open, instruments at rest.

        The open hand's fingers sag slightly under gravity against their servos (about 0.01 rad
        for a vertical hand); they are let settle for :data:`HAND_SETTLE_TIME` with the arm pinned
        at ``q``, so that the run starts at rest rather than with a finger transient that would
        push the arm. The clock then restarts at 0.

        Args:
            q: Arm joint positions (7,) [rad], inside the joint limits.
            qd: Arm joint velocities (7,) [rad/s]; default zero.

        Raises:
            ShapeError: Wrong shapes or non-finite values.
            TrocarError: ``q`` outside the joint limits.
        """
        q_arr = as_float_array(q, "q", trailing=(iiwa14.N_JOINTS,)).reshape(iiwa14.N_JOINTS)
        qd_arr = (
            np.zeros(iiwa14.N_JOINTS) if qd is None else as_float_array(qd, "qd", trailing=(7,))
        )
        if np.any(q_arr < iiwa14.Q_MIN) or np.any(q_arr > iiwa14.Q_MAX):
            raise TrocarError(f"q must lie inside the joint limits +-{np.round(iiwa14.Q_MAX, 4)}")
        d = self._live()
        self.finger_hold.reset()
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = self._rest_qpos
        d.qpos[self._hand_q] = 0.0
        d.qpos[self._arm_q] = q_arr
        self._settle_with_arm_pinned(HAND_SETTLE_TIME)
        warnings = [d.warning[i].number for i in range(len(d.warning))]
        rested = np.array(d.qpos)
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = rested
        d.qvel[self._arm_v] = qd_arr.reshape(iiwa14.N_JOINTS)
        for i, number in enumerate(warnings):
            d.warning[i].number = number
        mujoco.mj_forward(self.model, d)
        self._primed = False
        self.clipped_steps = 0
        self._grip = self._grip_sense = None
        self.journal = []

    def step(self, tau_arm: npt.ArrayLike, hand_ctrl: npt.ArrayLike | None = None) -> bool:
        """Advance one control period with arm torques and hand servo targets held.

        Args:
            tau_arm: Arm joint torques (7,) [N m]; clipped to the iiwa 14 limits.
            hand_ctrl: Hand targets (4,) in ``bh282.ACTUATOR_NAMES`` order (spread, flex 1..3)
                [rad]; clipped to their ranges; default: open (all zero).

        Returns:
            Whether any arm torque was clipped.

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or infinite torque or target (the message names which).
        """
        d = self._live()
        v = self._views if self._views.data is d else self._refresh(d)
        tau = np.asarray(tau_arm, dtype=np.float64)
        if tau.shape != (iiwa14.N_JOINTS,):
            raise ShapeError(f"tau_arm must have shape (7,) [N m], got shape {tau.shape}")
        if self.faults is not None and np.isfinite(tau).all():
            tau = self.faults.torque(tau)
        finite, clipped = clip_into(tau, self._tau_min, self._tau_max, v.ctrl, self._arm_u)
        if not finite:
            raise NonFiniteError(_not_finite("tau_arm", tau, iiwa14.JOINT_NAMES, "N m"))
        if hand_ctrl is None:
            v.ctrl[v.hand_u] = 0.0
        else:
            hand = np.asarray(hand_ctrl, dtype=np.float64)
            if hand.shape != (len(self._hand_u),):
                raise ShapeError(
                    f"hand_ctrl must have shape ({len(self._hand_u)},) [rad] "
                    f"({', '.join(bh282.ACTUATOR_NAMES)}), got shape {hand.shape}"
                )
            if not clip_into(hand, self._hand_lo, self._hand_hi, v.ctrl, self._hand_u)[0]:
                raise NonFiniteError(_not_finite("hand_ctrl", hand, bh282.ACTUATOR_NAMES, "rad"))
        if self._primed:  # the sense computed the first half of this step
            self._primed = False
            mujoco.mj_step2(self.model, d)
            if self.substeps > 1:
                mujoco.mj_step(self.model, d, self.substeps - 1)
        else:
            mujoco.mj_step(self.model, d, self.substeps)
        self.finger_hold.update(d)
        self.clipped_steps += clipped
        return clipped

    def attach_wall(self, wall: AbdominalWall | None) -> None:
        """Let ``wall`` act on its instrument from the next :meth:`sense` on (None: remove it).

        The wall force is computed by :meth:`sense` from the state it reads and held for the
        steps until the next :meth:`sense` (the tick loop senses before every step).
        """
        if self.wall is not None:
            self.wall.release(self._live())
        self.wall = wall

    def attach_faults(self, faults: Faults | None) -> None:
        """Inject ``faults`` from the next :meth:`sense` and :meth:`step` on (None: remove them)."""
        if self.faults is not None:
            self.faults.release(self)
        self.faults = faults

    def hold(self, X_HI0: npt.ArrayLike | None) -> None:
        """Set the grasp reference slip is sensed against (the instrument in the palm frame).

        Args:
            X_HI0: The instrument body's pose in the palm frame (4, 4) [m] when the grasp was
                made; None: the hand holds nothing (slip is NaN).
        """
        self._grip = (
            None if X_HI0 is None else as_float_array(X_HI0, "X_HI0", trailing=(4, 4)).reshape(4, 4)
        )
        self._grip_sense = None if self._grip is None else self._sense_grip(self._grip)

    def _sense_grip(self, X_HI0: FloatArray) -> GripSense:
        d = self._live()
        return GripSense(d.xpos, d.xmat, self._palm, self._instrument, X_HI0)

    def sense(self) -> WorldSample:
        """Read every sensor of the current state into one :class:`WorldSample`.

        Computes the position and velocity stage of the current state first (``mj_step1``, the
        first half of the next :meth:`step`), so that sites and bodies describe the current
        state rather than the start of the last step; an attached wall then computes and applies
        its force for the next steps. Contact forces and touch cells are those of the last step.
        """
        d = self._live()
        faults = self.faults
        offset = _ZERO3 if faults is None else faults.before_sense(self)
        if not self._primed:
            # The contacts of the last step, before mj_step1 makes those of the current state.
            self._rim = self._rim_force(d)
            self._touch = self._touch_cells(d) if self.sense_tactile else None
        elif self.sense_tactile and self._touch is None:
            self._touch = self.tactile()
        mujoco.mj_step1(self.model, d)
        self._primed = True
        if self.wall is not None:
            wall_active, wall_vec, wall_force = self.wall.apply_force(d, refresh=False)
        else:
            wall_active, wall_vec, wall_force = False, _ZERO3, 0.0
        v = self._views if self._views.data is d else self._refresh(d)
        t = float(d.time)
        tracked, tracker_ok, tracker_age = self._tracked(v.qpos), True, 0.0
        if faults is not None:
            tracked, tracker_ok, tracker_age = faults.track(t, tracked)
        sc = self.scene
        R = v.site_xmat[sc.axis_site].reshape(3, 3).copy()
        slip_m = slip_rad = float("nan")
        if self._grip_sense is not None:
            slip_m, slip_rad = self._grip_sense.slip()
        # Positional, in WorldSample's field order (every tick: cheaper than keywords).
        return WorldSample(
            t,
            v.qpos[v.arm_q].copy(),  # q
            v.qvel[v.arm_v].copy(),  # qd
            v.qpos[v.hand_q].copy(),  # hand_qpos
            v.site_xpos[sc.tip_site].copy(),  # tip
            R[:, 2].copy(),  # axis
            v.site_xpos[sc.flange_site].copy(),  # flange
            R,  # R_WT
            tracked,  # X_WI
            wall_force,
            wall_active,
            self._rim,  # rim_force
            slip_m,
            slip_rad,
            _NO_TOUCH if self._touch is None else self._touch,  # tactile
            v.qpos[self._instruments_q].reshape(-1, 7),  # instrument_qpos
            wall_vec,  # wall_force_vec
            offset,  # patient_offset
            tracker_ok,
            tracker_age,  # tracker_age_s
        )

    def complete(self) -> None:
        """Finish the forward dynamics of a state a sense has begun and no step has advanced.

        After a sense the contacts are those of the current state but their forces are not
        computed yet; a tick loop that a monitor stops there calls this, so that whoever reads
        the world next finds the contacts of its current state with their forces (and the
        actuator forces of the last command), as ``mj_forward`` would leave them. The touch
        cells and the next step stay as they are. Nothing to do after a step.
        """
        if self._primed and self.data is not None:
            mujoco.mj_forwardSkip(self.model, self.data, mujoco.mjtStage.mjSTAGE_VEL, 1)

    def _refresh(self, d: mujoco.MjData) -> _Views:
        self._views = _Views(d, self)
        if self._grip is not None:
            self._grip_sense = self._sense_grip(self._grip)
        return self._views

    def _rim_force(self, d: mujoco.MjData) -> float:
        """``contact_force(instrument, phantom)`` with the geoms' codes looked up once."""
        n = int(d.ncon)
        if n == 0:
            return 0.0
        c = d.contact
        if not rim_contact(c.geom, self._rim_code):
            return 0.0
        codes = self._rim_code[c.geom[:n]]
        touching = codes[:, 0] * codes[:, 1] == 2
        if self._elliptic:
            address = c.efc_address[:n][touching]
            return float(d.efc_force[address[address >= 0]].sum())
        return self.contact_force(self._instrument, self._phantom)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self._live().time)

    @property
    def q(self) -> FloatArray:
        """Arm joint positions (7,) [rad]."""
        return np.array(self._live().qpos[self._arm_q])

    @property
    def qd(self) -> FloatArray:
        """Arm joint velocities (7,) [rad/s]."""
        return np.array(self._live().qvel[self._arm_v])

    @property
    def tau(self) -> FloatArray:
        """Arm motor torques applied in the last step (7,) [N m] (after clipping)."""
        d = self._live()
        v = self._views if self._views.data is d else self._refresh(d)
        return v.actuator_force[v.arm_u].copy()

    @property
    def hand_targets(self) -> FloatArray:
        """The hand servo targets last commanded (4,) [rad] (``bh282.ACTUATOR_NAMES`` order)."""
        return np.array(self._live().ctrl[self._hand_u])

    @property
    def hand_qpos(self) -> FloatArray:
        """Hand joint positions (8,) in ``bh282.JOINT_NAMES`` order [rad]."""
        return np.array(self._live().qpos[self._hand_q])

    def body_pose(self, body: int | str) -> FloatArray:
        """Pose ``X_W<body>`` (4, 4) [m] of a body (id or name) in the current kinematics."""
        d = self._live()
        index = self.model.body(body).id
        X = np.eye(4)
        X[:3, :3] = d.xmat[index].reshape(3, 3)
        X[:3, 3] = d.xpos[index]
        return X

    def contact_force(self, body1: int | str, body2: int | str) -> float:
        """Sum of the normal forces [N] of the current contacts between two bodies' geoms.

        Reads the contacts of the last step (MuJoCo's ``efc_force`` for elliptic cones, where
        each contact's first row is its normal force; ``mj_contactForce`` otherwise); between a
        sense and its step, those of the current state (:meth:`complete`).
        """
        self.complete()
        m, d = self.model, self._live()
        n = int(d.ncon)
        if n == 0:
            return 0.0
        a, b = int(m.body(body1).id), int(m.body(body2).id)
        c = d.contact
        g1, g2 = m.geom_bodyid[c.geom1[:n]], m.geom_bodyid[c.geom2[:n]]
        index = np.flatnonzero(((g1 == a) & (g2 == b)) | ((g1 == b) & (g2 == a)))
        address = c.efc_address[:n][index]
        if m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC:
            return float(d.efc_force[address[address >= 0]].sum())
        wrench = np.zeros(6)
        total = 0.0
        for i in index:
            mujoco.mj_contactForce(m, d, int(i), wrench)
            total += float(wrench[0])
        return total

    def tactile(self) -> FloatArray:
        """The 96 touch cells (96,) [N], in ``bh282.TACTILE_SENSORS`` order (fingers, palm).

        Those of the last step (see the module docstring); between a sense and its step, those
        the sense read, or where it read none, those of the current state's contacts.
        """
        d = self._live()
        if not self._primed:
            return self._touch_cells(d)
        if self._touch is not None:
            return self._touch.copy()
        self.complete()  # the current contacts' forces, as mj_forward leaves them
        return self._touch_cells(d)

    def _touch_cells(self, d: mujoco.MjData) -> FloatArray:
        """The touch cells of the contacts and forces in ``d``: MuJoCo's sensor stage, run now."""
        opt = self.model.opt
        flags = int(opt.disableflags)
        opt.disableflags = flags & ~self._sensors_off
        try:
            mujoco.mj_sensorAcc(self.model, d)
        finally:
            opt.disableflags = flags
        return np.array(d.sensordata[self._tactile])

    def tracker_pose(self, name: str | None = None) -> FloatArray:
        """Pose ``X_WI`` of an instrument body (4, 4) [m], with the tracker's Gaussian noise.

        Args:
            name: Instrument body name; default the world's ``instrument_name``.

        Raises:
            UnknownNameError: ``name`` is not an instrument of the scene.
        """
        key = self.scene.instrument_name if name is None else name
        if key not in self._instrument_q:
            allowed = ", ".join(self._instrument_q)
            raise UnknownNameError(f"unknown instrument {key!r}; allowed: {allowed}")
        d = self._live()
        qpos = (self._views if self._views.data is d else self._refresh(d)).qpos
        return self._tracked(qpos, self._instrument_q[key])

    def _tracked(self, qpos: FloatArray, address: int | None = None) -> FloatArray:
        """The tracker's pose of the instrument whose free joint starts at ``address`` in qpos."""
        a = self._tracked_q if address is None else address
        X = pose_of_qpos(qpos[a : a + 7])
        noise = self.tracker_noise
        return perturb_pose(X, self._rng, noise.position_std, noise.rotation_std)

    @property
    def mujoco_warnings(self) -> int:
        """Sum of MuJoCo's warning counters since the last reset (its settling included)."""
        d = self._live()
        return int(sum(d.warning[i].number for i in range(len(d.warning))))

    def close(self) -> None:
        """Release the simulation data; later use raises :class:`~trocar.TrocarError`."""
        self.wall = None
        self.faults = None
        self.data = None

    def __enter__(self) -> World:
        """Use as a context manager that closes the world on exit."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the world."""
        self.close()


#: The touch cells of a sample that reads none (:attr:`World.sense_tactile` False).
_NO_TOUCH = np.full(len(bh282.TACTILE_SENSORS), np.nan)
_NO_TOUCH.setflags(write=False)
#: The patient's offset without faults and the wall force without a wall (read only).
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


class _Views:
    """Numpy views of the fixed-size MjData arrays the tick loop reads, and its index spans.

    Each attribute access of an MjData array makes a new numpy view; the tick loop reads a dozen
    of them per tick, so it keeps these (valid as long as the MjData lives: it never reallocates).
    """

    def __init__(self, d: mujoco.MjData, world: World) -> None:
        self.data = d
        self.qpos: FloatArray = d.qpos
        self.qvel: FloatArray = d.qvel
        self.ctrl: FloatArray = d.ctrl
        self.site_xpos: FloatArray = d.site_xpos
        self.site_xmat: FloatArray = d.site_xmat
        self.xpos: FloatArray = d.xpos
        self.xmat: FloatArray = d.xmat
        self.actuator_force: FloatArray = d.actuator_force
        self.arm_q, self.arm_v = index_span(world._arm_q), index_span(world._arm_v)
        self.arm_u, self.hand_u = index_span(world._arm_u), index_span(world._hand_u)
        self.hand_q = index_span(world._hand_q)
