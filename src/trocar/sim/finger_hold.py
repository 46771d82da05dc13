"""The Barrett hand's worm drives: a hand whose motors have stopped holds what it grasps stiffly.

Each of the hand's four motors (the spread and the three flexes) drives its links through a worm
gear, which cannot be back-driven: a real finger whose motor has stopped holds its links where
they are. The scene models each motor as a position servo (``bh_spread``, ``bh_f<k>_flex``) on
its tendon and a finger's 3:1 link ratio as the coupling spring of stiffness ``k_soft``
(:data:`trocar.robots.bh282.COUPLING_STIFFNESS`) on ``c = q_distal - q_proximal / 3``, soft
enough that the distal link keeps closing when the proximal one is blocked (the TorqueSwitch's
breakaway). Those servos and that spring also let a held instrument push the fingers back: about
0.3 mm per m/s^2 of its acceleration, on teleoperated presses.

:class:`FingerHold` engages the worm drives' lock. Once a motor's target has stayed the same,
and its servo has stayed below its force limit (it is not stalled against a block), for
:data:`trocar.robots.bh282.HOLD_TIME`, the equality constraints of its drive
(:data:`trocar.robots.bh282.LOCKS`: its tendon and, for a flex drive, its finger's coupling) are
switched on at the lengths they have then:

    L_tendon = L_h,   c = c_h      (soft constraints: LOCK_SOLREF, LOCK_SOLIMP).

Nothing jumps: at that instant the servo and the spring carry the load, and they keep carrying
what they carry (the servo's length and the spring's angle stay where they were); the locks
carry what comes on the finger after it stopped (and what a servo still converging on its
target pushes). That is what the breakaway measures: a
new target, a saturated servo, or an overload releases the lock (the servo and the spring alone
again), an overload being a lock that carries more than its drive could: more than the servo's
force limit along the drive's tendon, or ``bh282.COUPLING_BREAKAWAY`` on a coupling, as the
TorqueSwitch's clutch lets go under an overload. It locks again after the hold time. Checked
once per control period, after the step, from the constraint forces of that step. A grasp's
closing, the tactile force loop's corrections and the breakaway all happen with the servos and
springs alone, as without the hold.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trocar.errors import ModelError
from trocar.geometry.arrays import BoolArray, FloatArray, IndexArray
from trocar.kinematics.compiled import compiled
from trocar.robots import bh282

#: MuJoCo's code of an equality constraint's rows (they come first among a step's constraints).
_EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)


class FingerHold:
    """The worm-drive locks of the hand's four motors in one MjModel and its MjData.

    The four drives are ``bh282.ACTUATOR_NAMES`` (spread, flex 1..3); a flex drive also locks its
    finger's coupling tendon.

    Args:
        model: A model with the hand's actuators, tendons and locks (hand alone or scene).
        period: The period between :meth:`update` calls [s].
        hold_time: How long a motor's target must stay the same, its servo unsaturated, before
            its lock engages [s], >= 0.

    Raises:
        ModelError: An actuator, tendon or lock is missing or not as the hand defines it, or
            ``period`` or ``hold_time`` is out of range.
    """

    def __init__(
        self, model: mujoco.MjModel, period: float, hold_time: float = bh282.HOLD_TIME
    ) -> None:
        """Find the actuators, their tendons and the locks of those tendons."""
        if not (period > 0.0 and hold_time >= 0.0):
            raise ModelError(f"need period > 0 and hold_time >= 0 s, got {period}, {hold_time}")
        locks = {tendon: _lock(model, name, tendon) for name, tendon in bh282.LOCKS}
        rows = []
        for name in bh282.ACTUATOR_NAMES:
            try:
                a = int(model.actuator(name).id)
            except KeyError as error:
                raise ModelError(f"the model has no hand actuator {name!r}") from error
            tendon = model.tendon(int(model.actuator_trnid[a, 0])).name
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_TENDON or tendon not in locks:
                raise ModelError(f"{name} must drive a locked tendon of the hand")
            coupling = name.replace("_flex", "_coupling")
            row = [a, *locks[tendon], -1, -1]
            if name != "bh_spread":
                if coupling not in locks:
                    raise ModelError(f"the model has no lock of the coupling {coupling!r}")
                row[3:] = locks[coupling]
            rows.append(row)
        self.model = model
        self.hold_ticks = round(hold_time / period)
        # One row per drive: actuator, drive tendon, its lock, coupling tendon, its lock (-1).
        self._index: IndexArray = np.array(rows, dtype=np.intp)
        self._locks: IndexArray = self._index[:, [2, 4]]
        self._param: FloatArray = np.column_stack(
            [
                model.actuator_forcerange[self._index[:, 0], 1],
                np.full(len(rows), float(self.hold_ticks)),
                np.full(len(rows), bh282.COUPLING_BREAKAWAY),
                model.tendon_length0[self._index[:, 1]],
                np.where(self._index[:, 3] >= 0, model.tendon_length0[self._index[:, 3]], 0.0),
            ]
        )
        # Per lock (equality constraint id): its drive and 0 (tendon) or 1 (coupling), or -1.
        self._owner: IndexArray = np.full((model.neq, 2), -1, dtype=np.intp)
        for n, (drive, coupling) in enumerate(self._locks):
            self._owner[drive] = (n, 0)
            if coupling >= 0:
                self._owner[coupling] = (n, 1)
        # Per drive: periods since its last change, its last target, whether locked (1.0), and
        # the loads its two locks carried in the last step [N, N m].
        self._state: FloatArray = np.zeros((len(rows), 5))
        self._state[:, 1] = np.nan
        self._eq_data: FloatArray = model.eq_data
        self._data: mujoco.MjData | None = None
        self._data_views: tuple[FloatArray, FloatArray, FloatArray, BoolArray] | None = None

    @property
    def engaged(self) -> BoolArray:
        """Whether each drive's lock is engaged (``bh282.ACTUATOR_NAMES`` order)."""
        return np.asarray(self._state[:, 2] == 1.0)

    @property
    def loads(self) -> FloatArray:
        """What each drive's locks carried in the last step (4, 2): tendon [N], coupling [N m].

        Signed as MuJoCo's constraint forces (along the tendon's length); zero where unlocked.
        """
        return np.array(self._state[:, 3:5])

    def reset(self, data: mujoco.MjData | None = None) -> None:
        """Release every lock (in ``data``, if given) and forget the targets."""
        if data is not None:
            locks = self._locks[self._locks >= 0]
            data.eq_active[locks] = False
        self._state[:, 0] = 0.0
        self._state[:, 1] = np.nan
        self._state[:, 2:] = 0.0

    def update(self, data: mujoco.MjData) -> None:
        """Count, engage or release each drive's lock from ``data``'s last step."""
        if data is not self._data or self._data_views is None:  # each access makes a new view
            self._data = data
            self._data_views = (data.ctrl, data.actuator_force, data.ten_length, data.eq_active)
        ctrl, force, length, active = self._data_views
        # The constraint rows change from step to step: their views are made anew.
        _update(
            ctrl,
            force,
            length,
            active,
            self._eq_data,
            data.efc_type,
            data.efc_id,
            data.efc_force,
            self._owner,
            self._index,
            self._param,
            self._state,
        )


def _lock(model: mujoco.MjModel, name: str, tendon: str) -> tuple[int, int]:
    """``(tendon id, lock id)`` of the lock ``name`` on ``tendon``, checked."""
    try:
        e, t = int(model.equality(name).id), int(model.tendon(tendon).id)
    except KeyError as error:
        raise ModelError(f"the model has no hand lock {name!r} on tendon {tendon!r}") from error
    if (
        model.eq_type[e] != mujoco.mjtEq.mjEQ_TENDON
        or model.eq_obj1id[e] != t
        or model.eq_obj2id[e] != -1
        or model.eq_active0[e]
    ):
        raise ModelError(f"{name} must be an inactive equality of the tendon {tendon} alone")
    return t, e


@compiled
def _update(
    ctrl: FloatArray,
    force: FloatArray,
    length: FloatArray,
    active: BoolArray,
    eq_data: FloatArray,
    efc_type: IndexArray,
    efc_id: IndexArray,
    efc_force: FloatArray,
    owner: IndexArray,
    index: IndexArray,
    param: FloatArray,
    state: FloatArray,
) -> None:
    """One period of :class:`FingerHold` (in place: ``state``, the locks' activity and lengths).

    ``index`` rows: actuator, drive tendon, its lock, coupling tendon, its lock (-1: none).
    ``param`` rows: the servo's force limit (also the breakaway load of the drive tendon), the
    hold's periods, the breakaway load of the coupling, the two tendons' lengths at ``qpos0`` (a
    lock holds ``L - L0 = eq_data[0]``).
    """
    state[:, 3:5] = 0.0
    for r in range(efc_type.shape[0]):  # the equality rows come first
        if efc_type[r] != _EQUALITY:
            break
        n, which = owner[efc_id[r], 0], owner[efc_id[r], 1]
        if n >= 0:
            state[n, 3 + which] = efc_force[r]
    for n in range(index.shape[0]):
        a, drive, coupling = index[n, 0], index[n, 2], index[n, 4]
        overload = state[n, 2] == 1.0 and (
            abs(state[n, 3]) > param[n, 0] or abs(state[n, 4]) > param[n, 2]
        )
        if ctrl[a] != state[n, 1] or abs(force[a]) >= param[n, 0] or overload:
            state[n, 0] = 0.0
            state[n, 1] = ctrl[a]
            if state[n, 2] == 1.0:
                state[n, 2] = 0.0
                active[drive] = False
                if coupling >= 0:
                    active[coupling] = False
            continue
        state[n, 0] += 1.0
        if state[n, 2] == 1.0 or state[n, 0] < param[n, 1]:
            continue
        state[n, 2] = 1.0
        eq_data[drive, 0] = length[index[n, 1]] - param[n, 3]
        active[drive] = True
        if coupling >= 0:
            eq_data[coupling, 0] = length[index[n, 3]] - param[n, 4]
            active[coupling] = True
