"""The Barrett hand's worm drives: a hand whose motors have stopped holds what it grasps stiffly.

Each of the hand's four motors (the spread and the three flexes) drives its links through a worm
gear, which cannot be back-driven: a real finger whose motor has stopped holds its links where
they are. The scene models each motor as a position servo (``bh_spread``, ``bh_f<k>_flex``) and a
finger's 3:1 link ratio as the coupling spring of stiffness ``k_soft``
(:data:`trocar.robots.bh282.COUPLING_STIFFNESS`) on ``c = q_distal - q_proximal / 3``, soft enough
that the distal link keeps closing when the proximal one is blocked (the TorqueSwitch's
breakaway). Those servos and that spring also let a held instrument push the fingers back: about
0.3 mm per m/s^2 of its acceleration, on teleoperated presses.

:class:`FingerHold` engages the worm drives' hold. Once a motor's target has stayed the same, and
its servo has stayed below its force limit (it is not stalled against a block), for
:data:`trocar.robots.bh282.HOLD_TIME`, its servo stiffens from ``kp, kv`` to the hold gains
(:data:`trocar.robots.bh282.HOLD_FLEX_GAINS`, :data:`trocar.robots.bh282.HOLD_SPREAD_GAINS`) about
the length ``L_h`` it has then, and a flex's coupling spring stiffens to ``k_hold``
(:data:`trocar.robots.bh282.COUPLING_HOLD_STIFFNESS`). Neither force jumps:

    servo:    kp u - kp_h L - kv_h dL/dt + (kp_h - kp) L_h      (= kp (u - L_h) at L = L_h)
    coupling: k_hold (c - r),  r = c_h - k_soft (c_h - r_0) / k_hold

A new target, a saturated servo, or an overload releases the hold (the model's own gains and
spring again): since it engaged, the held servo's force has changed by more than
``bh282.HOLD_BREAKAWAY[0]`` or the coupling's torque by more than ``bh282.HOLD_BREAKAWAY[1]``,
as the TorqueSwitch's clutch lets go under an overload. It engages again after the hold time.
Checked once per control period, after the step. A grasp's closing, the tactile force loop's
corrections and the breakaway all happen with the model's own gains, as without the hold.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trocar.errors import ModelError
from trocar.geometry.arrays import BoolArray, FloatArray, IndexArray
from trocar.kinematics.compiled import compiled
from trocar.robots import bh282


class FingerHold:
    """The worm-drive hold of the hand's four motors in one MjModel (their gains and springs).

    The four drives are ``bh282.ACTUATOR_NAMES`` (spread, flex 1..3); a flex drive also holds its
    finger's coupling tendon.

    Args:
        model: A model with the hand's actuators and coupling tendons (hand alone or scene).
        period: The period between :meth:`update` calls [s].
        hold_time: How long a motor's target must stay the same, its servo unsaturated, before
            its hold engages [s], >= 0.

    Raises:
        ModelError: An actuator or coupling tendon is missing or not as the hand defines it, or
            ``period`` or ``hold_time`` is out of range.
    """

    def __init__(
        self, model: mujoco.MjModel, period: float, hold_time: float = bh282.HOLD_TIME
    ) -> None:
        """Find the actuators, their couplings and the couplings' joint coordinates."""
        if not (period > 0.0 and hold_time >= 0.0):
            raise ModelError(f"need period > 0 and hold_time >= 0 s, got {period}, {hold_time}")
        actuators, gains, tendons, qadr, coef = [], [], [], [], []
        for name in bh282.ACTUATOR_NAMES:
            try:
                actuators.append(int(model.actuator(name).id))
            except KeyError as error:
                raise ModelError(f"the model has no hand actuator {name!r}") from error
            if name == "bh_spread":
                gains.append(bh282.HOLD_SPREAD_GAINS)
                tendons.append(-1)
                qadr.append([0, 0])
                coef.append([0.0, 0.0])
                continue
            gains.append(bh282.HOLD_FLEX_GAINS)
            coupling = name.replace("_flex", "_coupling")
            try:
                i = int(model.tendon(coupling).id)
            except KeyError as error:
                raise ModelError(f"the model has no coupling tendon {coupling!r}") from error
            start, count = int(model.tendon_adr[i]), int(model.tendon_num[i])
            wraps = range(start, start + count)
            if count != 2 or any(model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT for w in wraps):
                raise ModelError(f"{coupling} must be a fixed tendon of two joints")
            tendons.append(i)
            qadr.append([model.jnt_qposadr[model.wrap_objid[w]] for w in wraps])
            coef.append([model.wrap_prm[w] for w in wraps])
        self.model = model
        self._actuators: IndexArray = np.array(actuators, dtype=np.intp)
        self._bias: FloatArray = np.array(model.actuator_biasprm[self._actuators, :3])
        if np.any(self._bias[:, 0] != 0.0) or np.any(self._bias[:, 1] >= 0.0):
            raise ModelError(f"the hand actuators must be position servos, bias {self._bias}")
        self._tendons: IndexArray = np.array(tendons, dtype=np.intp)
        coupled = self._tendons >= 0
        self._soft: FloatArray = np.zeros(len(tendons))
        self._soft[coupled] = model.tendon_stiffness[self._tendons[coupled]]
        self._rest: FloatArray = np.zeros((len(tendons), 2))
        self._rest[coupled] = model.tendon_lengthspring[self._tendons[coupled]]
        self.hold_ticks = round(hold_time / period)
        # One row per drive, packed for the kernel (its columns are named in _update).
        self._index: IndexArray = np.column_stack([self._actuators, self._tendons, qadr])
        self._param: FloatArray = np.column_stack(
            [
                model.actuator_forcerange[self._actuators, 1],
                self._bias,
                np.array(gains, dtype=np.float64),
                np.array(coef, dtype=np.float64),
                self._soft,
                self._rest,
                np.full(len(tendons), bh282.COUPLING_HOLD_STIFFNESS),
                np.full(len(tendons), float(self.hold_ticks)),
                np.full(len(tendons), bh282.HOLD_BREAKAWAY[0]),
                np.full(len(tendons), bh282.HOLD_BREAKAWAY[1]),
            ]
        )
        # Per drive: periods since its last change, its last target, whether held (1.0), and the
        # servo length and coupling angle it was engaged at.
        self._state: FloatArray = np.zeros((len(tendons), 5))
        self._state[:, 1] = np.nan
        self._model_views = (
            model.actuator_biasprm,
            model.tendon_stiffness,
            model.tendon_lengthspring,
        )
        self._data: mujoco.MjData | None = None
        self._data_views: tuple[FloatArray, ...] = ()

    @property
    def engaged(self) -> BoolArray:
        """Whether each drive's hold is engaged (``bh282.ACTUATOR_NAMES`` order)."""
        return np.asarray(self._state[:, 2] == 1.0)

    def reset(self) -> None:
        """Release every hold and forget the targets (the next update counts from zero)."""
        self.model.actuator_biasprm[self._actuators, :3] = self._bias
        coupled = self._tendons >= 0
        self.model.tendon_stiffness[self._tendons[coupled]] = self._soft[coupled]
        self.model.tendon_lengthspring[self._tendons[coupled]] = self._rest[coupled]
        self._state[:, 0] = 0.0
        self._state[:, 1] = np.nan
        self._state[:, 2] = 0.0

    def update(self, data: mujoco.MjData) -> None:
        """Count, engage or release each drive's hold from ``data``'s last step."""
        if data is not self._data:  # each MjData attribute access makes a new view
            self._data = data
            self._data_views = (data.ctrl, data.actuator_force, data.actuator_length, data.qpos)
        ctrl, force, length, qpos = self._data_views
        biasprm, stiffness, lengthspring = self._model_views
        _update(
            ctrl,
            force,
            length,
            qpos,
            self._index,
            self._param,
            self._state,
            biasprm,
            stiffness,
            lengthspring,
        )


@compiled
def _update(
    ctrl: FloatArray,
    force: FloatArray,
    length: FloatArray,
    qpos: FloatArray,
    index: IndexArray,
    param: FloatArray,
    state: FloatArray,
    biasprm: FloatArray,
    stiffness: FloatArray,
    lengthspring: FloatArray,
) -> None:
    """One period of :class:`FingerHold` (in place: ``state``, the model's gains and springs).

    ``index`` rows: actuator, coupling tendon (-1: none), the coupling's two qpos addresses.
    ``param`` rows: force limit, the servo's bias (0, -kp, -kv), hold kp and kv, the coupling's
    two coefficients, its stiffness and rest lengths, the hold stiffness, the hold's periods, the
    breakaway force of the servo and torque of the coupling.
    """
    for n in range(index.shape[0]):
        a, t = index[n, 0], index[n, 1]
        c = 0.0
        if t >= 0:
            c = param[n, 6] * qpos[index[n, 2]] + param[n, 7] * qpos[index[n, 3]]
        overload = state[n, 2] == 1.0 and (
            param[n, 4] * abs(length[a] - state[n, 3]) > param[n, 13]
            or (t >= 0 and param[n, 11] * abs(c - state[n, 4]) > param[n, 14])
        )
        if ctrl[a] != state[n, 1] or abs(force[a]) >= param[n, 0] or overload:
            state[n, 0] = 0.0
            state[n, 1] = ctrl[a]
            if state[n, 2] == 1.0:
                state[n, 2] = 0.0
                for j in range(3):
                    biasprm[a, j] = param[n, 1 + j]
                if t >= 0:
                    stiffness[t] = param[n, 8]
                    lengthspring[t, 0] = param[n, 9]
                    lengthspring[t, 1] = param[n, 10]
            continue
        state[n, 0] += 1.0
        if state[n, 2] == 1.0 or state[n, 0] < param[n, 12]:
            continue
        state[n, 2] = 1.0
        state[n, 3] = length[a]
        state[n, 4] = c
        kp, kp_h, kv_h = -param[n, 2], param[n, 4], param[n, 5]
        biasprm[a, 0] = (kp_h - kp) * length[a]
        biasprm[a, 1] = -kp_h
        biasprm[a, 2] = -kv_h
        if t >= 0:
            k_hold = param[n, 11]
            r = c - param[n, 8] * (c - param[n, 9]) / k_hold
            stiffness[t] = k_hold
            lengthspring[t, 0] = r
            lengthspring[t, 1] = r
