"""The arm controller's own dynamics model: iiwa 14 + Barrett hand (+ payload) in MuJoCo.

This is a second, separate MjModel/MjData built from the scene asset with the instruments removed,
contacts disabled and a massless ``controller_payload`` body at the flange whose mass and inertia
are set after a grasp. It never reads the simulated world's MjData; the world's state reaches it
only as the joint values the controller measures.

Dynamics of the 7 arm joints with the hand joints locked at :attr:`ArmDynamicsModel.hand_qpos`:

    M(q) = M_rb(q) + diag(armature),   h(q, qd) = C(q, qd) qd + g(q) + diag(damping) qd

with ``M_rb`` the rigid-body inertia of everything carried by the arm (``mj_makeM``), ``C qd + g``
from recursive Newton-Euler (``mj_rne``), and rotor armature and viscous damping from the model's
joints. :meth:`ArmDynamicsModel.inverse_dynamics` evaluates ``M(q) qdd + h(q, qd)`` with one RNE
pass (no dense matrix).
"""

from __future__ import annotations

import copy
import functools
import math

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import ModelError, ShapeError, TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array, index_span
from trocar.geometry.so3 import quaternion_from_matrix
from trocar.kinematics.compiled import compiled
from trocar.robots import asset_path, bh282, iiwa14, instrument, scene

#: Name of the payload body the controller model adds at the flange.
PAYLOAD_BODY = "controller_payload"
#: The root body of the arm in the scene (everything the arm carries hangs below it).
ARM_ROOT = "iiwa_base"


def _keep_only_the_arm(spec: mujoco.MjSpec) -> None:
    """Remove what the arm's dynamics never see: the static scene, the sensors and the sites.

    The tables, the phantom (about 500 geoms) and the world's geoms are bodies and geoms
    without joints, not carried by the arm; sensors and sites have no mass. Every kinematics
    call would still place all of them; without them the model's inverse dynamics give the same
    bits (the arm's bodies keep their order), about 3 times faster.
    """
    arm_root = spec.body(ARM_ROOT)
    for body in list(spec.worldbody.bodies):
        if body.name != arm_root.name:
            spec.delete(body)
    for element in (*spec.worldbody.geoms, *spec.sensors, *spec.sites):
        spec.delete(element)


def controller_spec(trimmed: bool = True) -> mujoco.MjSpec:
    """The controller's model as a spec: the scene minus the instruments, plus the payload body.

    Args:
        trimmed: Leave out everything the arm does not carry (see :func:`_keep_only_the_arm`).
    """
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    for name in scene.INSTRUMENT_NAMES:
        spec.delete(spec.body(name))
    flange = spec.site(iiwa14.FLANGE_SITE)
    payload = flange.parent.add_body(name=PAYLOAD_BODY, pos=flange.pos, quat=flange.quat)
    payload.explicitinertial = True
    payload.mass = 0.0
    payload.inertia = [0.0, 0.0, 0.0]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    if trimmed:
        _keep_only_the_arm(spec)
    return spec


@functools.cache
def instrument_inertia() -> FloatArray:
    """An instrument's inertia about its centre of mass, in its body frame I (3, 3) [kg m^2].

    As MuJoCo computes it from the instrument's geoms (handle and shaft, ``instrument.xml``).
    """
    model = mujoco.MjModel.from_xml_path(str(asset_path("instrument")))
    body = model.body(instrument.BODY).id
    axes = np.zeros(9)
    mujoco.mju_quat2Mat(axes, model.body_iquat[body])
    R = axes.reshape(3, 3)
    inertia: FloatArray = R @ np.diag(model.body_inertia[body]) @ R.T
    inertia.setflags(write=False)
    return inertia


@functools.cache
def _compiled() -> mujoco.MjModel:
    """The controller's model, compiled once per process (:func:`controller_spec`)."""
    try:
        model: mujoco.MjModel = controller_spec().compile()
    except (ValueError, KeyError) as error:
        raise ModelError(f"the controller's dynamics model does not compile: {error}") from error
    return model


class ArmDynamicsModel:
    """Implements :class:`trocar.control.ArmDynamics` on its own MuJoCo model of arm and hand.

    Raises:
        ModelError: The model does not compile.
    """

    def __init__(self) -> None:
        """Build the controller's model (scene minus instruments, plus the payload body)."""
        # A copy of the model compiled once per process: each instance sets its own payload.
        self.model = copy.copy(_compiled())
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm_q = np.array([m.joint(n).qposadr[0] for n in iiwa14.JOINT_NAMES])
        self._arm_v = np.array([m.joint(n).dofadr[0] for n in iiwa14.JOINT_NAMES])
        self._hand_q = np.array([m.joint(n).qposadr[0] for n in bh282.JOINT_NAMES])
        self._armature = np.array(m.dof_armature[self._arm_v])
        self._damping = np.array(m.dof_damping[self._arm_v])
        self._payload = m.body(PAYLOAD_BODY).id
        self._rne = np.zeros(m.nv)
        self._M = np.zeros((m.nv, m.nv))
        d = self.data
        self._qpos, self._qvel, self._qacc = d.qpos, d.qvel, d.qacc
        self._arm_qs, self._arm_vs = index_span(self._arm_q), index_span(self._arm_v)
        self._hand_qs = index_span(self._hand_q)

    @property
    def hand_qpos(self) -> FloatArray:
        """Hand joint positions the model assumes, in ``bh282.JOINT_NAMES`` order [rad]."""
        return np.array(self.data.qpos[self._hand_q])

    def set_hand_qpos(self, q_hand: npt.ArrayLike) -> None:
        """Lock the hand joints at ``q_hand`` (``bh282.JOINT_NAMES`` order) [rad]."""
        value = np.asarray(q_hand, dtype=np.float64)
        # A sum is finite only if every term is (one that overflows is checked term by term).
        if value.shape != (len(bh282.JOINT_NAMES),) or not math.isfinite(value.sum()):
            value = as_float_array(q_hand, "q_hand", trailing=(len(bh282.JOINT_NAMES),))
        self._qpos[self._hand_qs] = value

    def set_payload(
        self,
        mass: float,
        *,
        p_EC: npt.ArrayLike = (0.0, 0.0, 0.0),
        I_C: npt.ArrayLike | None = None,
    ) -> None:
        """Set the payload rigidly held by the hand (e.g. after a grasp); ``mass = 0`` removes it.

        Args:
            mass: Payload mass [kg], >= 0.
            p_EC: Its centre of mass in the flange frame E [m] (3,).
            I_C: Its inertia about the centre of mass in E's axes (3, 3) [kg m^2]; default zero
                (a point mass). Must be symmetric positive semi-definite.

        Raises:
            TrocarError: Negative mass or an inertia that is not symmetric PSD.
        """
        if not mass >= 0.0:
            raise TrocarError(f"payload mass must be >= 0 kg, got {mass}")
        p = as_float_array(p_EC, "p_EC", trailing=(3,)).reshape(3)
        inertia = np.zeros((3, 3)) if I_C is None else as_float_array(I_C, "I_C", trailing=(3, 3))
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, atol=1e-12):
            raise ShapeError(f"I_C must be a symmetric (3, 3) matrix, got {inertia.tolist()}")
        principal, axes = np.linalg.eigh(inertia)
        if principal.min() < -1e-12:
            raise TrocarError(f"I_C must be positive semi-definite, eigenvalues {principal}")
        if np.linalg.det(axes) < 0.0:
            axes[:, 0] = -axes[:, 0]
        m, b = self.model, self._payload
        m.body_mass[b] = mass
        m.body_ipos[b] = p
        m.body_inertia[b] = np.maximum(principal, 0.0)
        m.body_iquat[b] = quaternion_from_matrix(axes)
        # The compiler marked the massless payload's inertial frame as the body's (ipos, iquat
        # zero): MuJoCo would then place it with the body's rotation and ignore iquat.
        m.body_sameframe[b] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE

    def hold_instrument(self, X_EI: npt.ArrayLike) -> None:
        """Set the payload to an instrument held at ``X_EI`` (its body pose in the flange frame).

        The instrument's mass at its centre of mass and its inertia (:func:`instrument_inertia`).
        """
        X = as_float_array(X_EI, "X_EI", trailing=(4, 4)).reshape(4, 4)
        R = X[:3, :3]
        self.set_payload(
            instrument.MASS,
            p_EC=R @ instrument.P_I_COM + X[:3, 3],
            I_C=R @ instrument_inertia() @ R.T,
        )

    def _kinematics(self, q: FloatArray, qd: FloatArray) -> None:
        # Only the arm's entries of qvel (and qacc) are ever written: the hand's stay zero.
        d = self.data
        self._qpos[self._arm_qs] = q
        self._qvel[self._arm_vs] = qd
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """Joint-space inertia ``M(q)`` of the arm joints (7, 7) [kg m^2], with armature."""
        self._kinematics(q, np.zeros(iiwa14.N_JOINTS))
        mujoco.mj_makeM(self.model, self.data)
        mujoco.mj_fullM(self.model, self.data, self._M)
        return np.array(self._M[np.ix_(self._arm_v, self._arm_v)])

    def bias(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Bias ``h(q, qd) = C(q, qd) qd + g(q) + D qd`` (7,) [N m]."""
        return self.inverse_dynamics(q, qd, np.zeros(iiwa14.N_JOINTS))

    def inverse_dynamics(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        """``M(q) qdd + h(q, qd)`` (7,) [N m], hand joints locked (zero hand acceleration)."""
        self._kinematics(q, qd)
        mujoco.mj_comVel(self.model, self.data)
        self._qacc[self._arm_vs] = qdd
        mujoco.mj_rne(self.model, self.data, 1, self._rne)
        return _joint_torque(self._rne[self._arm_vs], self._armature, qdd, self._damping, qd)


@compiled
def _joint_torque(
    rne: FloatArray, armature: FloatArray, qdd: FloatArray, damping: FloatArray, qd: FloatArray
) -> FloatArray:
    """``rne + armature qdd + damping qd`` per joint (numpy's operations in numpy's order)."""
    n = rne.shape[0]
    tau = np.empty(n)
    for i in range(n):
        tau[i] = (rne[i] + armature[i] * qdd[i]) + damping[i] * qd[i]
    return tau
