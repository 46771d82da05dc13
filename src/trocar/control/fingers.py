"""Per-finger tactile force control of the Barrett BH8-282 hand (paper Fig. 2).

Each control tick, for finger k with target normal force f_ref,k [N] and tactile force f_k [N]
(the sum of the 24 cells of its distal pad)::

    e_k   = f_ref,k - f_k                                  force error [N]
    ds_k  = dt kp e_k + kd (e_k - e_k,prev)                 PD, clipped to |ds_k| <= v_max dt [m]
    p_k'  = p_k + ds_k d_k                                 fingertip target moved along closing
    q_k   = finger_ik(p_k')                                joint angles (phi1, phi2, phi3) [rad]
    u_k   = clip(3/4 (phi2 + phi3), proximal range)        flex reference [rad]

The PD acts on the *rate* of the position correction (incremental form), so the correction is
``kp * integral(e) + kd * e`` and the force error vanishes at steady state. d_k is the unit tangent
of the finger's free-motion path (distal = proximal / 3, see :mod:`trocar.robots.bh282`) at the
current target: the direction the fingertip moves as the finger closes. The flex actuator servoes
the tendon coordinate 3/4 (q_prox + q_dist), which is the proximal angle in free motion, so u_k is
its reference; the target is then put back on the free-motion path at u_k, so it never drifts to
points the servo cannot reach and cannot wind up past a joint limit (a saturated finger holds its
limit and reports it). The spread is not force controlled: its reference is held (fingers 1 and 2
share the ``bh_spread`` actuator, finger 2 at -phi1).

Against a contact of stiffness K [N/m] (finger servo compliance in series with the object) and an
ideal position servo, the loop is s_{k+1} = s_k + a (s* - s_k) - b (s_k - s_{k-1}) with
a = kp dt K, b = kd K: it converges without overshoot for 0 < a, a + b <= 1 and b small (the
negative root, about -b / (1 - a), stays tiny). The defaults give a = 0.03, b = 0.005 for
K = 600 N/m: a time constant 1 / (kp K) of about 33 ms. With a first-order servo lag tau [s] the
approach at the rate limit overshoots by less than 1 % while kp K tau <= 0.3 (tested for
K = 300 .. 3000 N/m); beyond that the impact overshoot grows (about 46 % at kp K tau = 1.5), so
lower kp or max_speed for stiff contacts or slow servos.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import BoolArray, FloatArray, as_float_array
from trocar.kinematics.barrett import finger_fk, finger_ik_one
from trocar.robots import bh282

#: Tactile cells per finger pad and number of cells of the hand (3 fingers + palm).
CELLS_PER_PAD = bh282.N_TACTILE_PER_PAD
N_TACTILE = len(bh282.TACTILE_SENSORS)


class FingerControlError(TrocarError, ValueError):
    """Invalid gains, references or measurements for the finger force controller."""


@dataclass(frozen=True)
class FingerForceGains:
    """Gains and limits of the per-finger force loop.

    Attributes:
        kp: Proportional gain, target speed per force error [m/(N s)].
        kd: Derivative gain, target step per change of force error [m/N].
        max_speed: Rate limit of the fingertip target along the closing direction [m/s].
        dt: Control period [s].
    """

    kp: float = 0.05
    kd: float = 8e-6
    max_speed: float = 0.1
    dt: float = 0.001

    def __post_init__(self) -> None:
        """Validate the gains."""
        for name in ("kp", "kd", "max_speed", "dt"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise FingerControlError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.dt <= 0.0 or self.max_speed <= 0.0:
            raise FingerControlError("dt and max_speed must be > 0")


@dataclass(frozen=True)
class FingerState:
    """State of the three finger loops.

    Attributes:
        spread: Spread angle phi1 of finger 1 [rad] (finger 2 at -spread, finger 3 fixed at 0).
        flex: Flex references u_k of fingers 1..3 [rad], shape (3,).
        prev_error: Force errors of the previous tick [N], shape (3,); None before the first.
    """

    spread: float
    flex: FloatArray
    prev_error: FloatArray | None = field(default=None)


@dataclass(frozen=True)
class FingerCommand:
    """Output of one tick.

    Attributes:
        state: The state for the next tick.
        ctrl: References of the 4 hand actuators (``bh282.ACTUATOR_NAMES``): spread, then the
            flex of fingers 1..3 [rad], shape (4,).
        error: Force errors e_k [N], shape (3,).
        step: Target corrections ds_k after rate limiting [m], shape (3,).
        saturated: Whether each finger's reference is held at a joint limit, shape (3,).
    """

    state: FingerState
    ctrl: FloatArray
    error: FloatArray
    step: FloatArray
    saturated: BoolArray


def finger_forces(tactile: npt.ArrayLike) -> FloatArray:
    """Summed normal force on each finger pad.

    Args:
        tactile: The hand's touch sensor readings [N] in the order of
            ``bh282.TACTILE_SENSORS`` (24 per finger 1, 2, 3, then 24 palm), shape (..., 96).

    Returns:
        Force per finger [N], shape (..., 3).
    """
    cells = as_float_array(tactile, "tactile", trailing=(N_TACTILE,))
    pads = cells[..., : bh282.N_FINGERS * CELLS_PER_PAD]
    out: FloatArray = pads.reshape(*cells.shape[:-1], bh282.N_FINGERS, CELLS_PER_PAD).sum(-1)
    return out


def finger_spread(spread: float, finger: int) -> float:
    """Spread angle phi1 of finger 1, 2 or 3 in its base frame for the hand's spread [rad]."""
    return (spread, -spread, 0.0)[finger - 1]


def free_path_point(spread: float, flex: float, finger: int) -> FloatArray:
    """Fingertip in the finger base frame on the free-motion path (distal = flex / 3) [m]."""
    return finger_fk([finger_spread(spread, finger), flex, bh282.DISTAL_RATIO * flex])


def closing_direction(spread: float, flex: float, finger: int) -> FloatArray:
    """Unit tangent d of the free-motion path at a flex angle, in the finger base frame.

    With g = (1 + 1/3) u + beta: dr/du = -L2 sin u - 4/3 L3 sin g, dz/du = L2 cos u +
    4/3 L3 cos g, and d = (dr cos phi1, dr sin phi1, dz) / |.|.
    """
    _, L2, L3 = bh282.LINK_LENGTHS
    k = 1.0 + bh282.DISTAL_RATIO
    g = k * flex + bh282.DISTAL_BEND
    dr = -L2 * np.sin(flex) - k * L3 * np.sin(g)
    dz = L2 * np.cos(flex) + k * L3 * np.cos(g)
    phi1 = finger_spread(spread, finger)
    d = np.array([dr * np.cos(phi1), dr * np.sin(phi1), dz])
    out: FloatArray = d / np.linalg.norm(d)
    return out


@dataclass(frozen=True)
class FingerForceControl:
    """The force loops of the three fingers; :meth:`step` is a pure function of its arguments.

    Attributes:
        gains: Gains and limits.
    """

    gains: FingerForceGains = field(default_factory=FingerForceGains)

    def initial_state(self, *, spread: float, flex: npt.ArrayLike) -> FingerState:
        """State holding the given references.

        Args:
            spread: Spread of finger 1 [rad], in ``bh282.SPREAD_RANGE``.
            flex: Flex references of fingers 1..3 [rad], shape (3,), in ``bh282.PROXIMAL_RANGE``.

        Returns:
            The state.

        Raises:
            FingerControlError: A reference is outside its range.
        """
        u = as_float_array(flex, "flex", trailing=(3,))
        lo, hi = (float(v) for v in bh282.PROXIMAL_RANGE)
        s_lo, s_hi = (float(v) for v in bh282.SPREAD_RANGE)
        if u.shape != (3,) or np.any(u < lo) or np.any(u > hi):
            raise FingerControlError(f"flex must be 3 angles in [{lo}, {hi:.4f}] rad, got {u}")
        if not s_lo <= spread <= s_hi:
            raise FingerControlError(f"spread must be in [{s_lo}, {s_hi:.4f}] rad, got {spread}")
        return FingerState(spread=float(spread), flex=u.copy())

    def step(
        self, state: FingerState, *, force: npt.ArrayLike, reference: npt.ArrayLike
    ) -> FingerCommand:
        """One control tick of the three finger loops (see the module docstring for the math).

        Args:
            state: The current state.
            force: Measured normal force per finger [N], shape (3,) (see :func:`finger_forces`).
            reference: Target normal force per finger [N], shape (3,), >= 0.

        Returns:
            The actuator references, diagnostics and the next state.

        Raises:
            FingerControlError: ``force`` or ``reference`` is not 3 finite values, or a
                reference is negative.
        """
        f = as_float_array(force, "force", trailing=(3,))
        f_ref = as_float_array(reference, "reference", trailing=(3,))
        if f.shape != (3,) or f_ref.shape != (3,) or np.any(f_ref < 0.0):
            raise FingerControlError("force and reference must be 3 values, references >= 0 N")
        g = self.gains
        error = f_ref - f
        prev = error if state.prev_error is None else state.prev_error
        limit = g.max_speed * g.dt
        ds = np.clip(g.dt * g.kp * error + g.kd * (error - prev), -limit, limit)
        flex = np.empty(3)
        saturated = np.zeros(3, dtype=np.bool_)
        for k in range(3):
            flex[k], saturated[k] = _flex_step(
                state.spread, float(state.flex[k]), float(ds[k]), k + 1
            )
        next_state = FingerState(spread=state.spread, flex=flex, prev_error=error)
        ctrl = np.concatenate([[state.spread], flex])
        return FingerCommand(state=next_state, ctrl=ctrl, error=error, step=ds, saturated=saturated)


@functools.lru_cache(maxsize=256)
def _flex_step(spread: float, u: float, ds: float, finger: int) -> tuple[float, bool]:
    """One finger's new flex reference and whether it is held at a limit (see ``step``).

    A pure function of its arguments, cached: a finger that holds its reference (an anchor,
    whose force error and so ``ds`` are zero) asks the same question every tick.
    """
    lo, hi = (float(v) for v in bh282.PROXIMAL_RANGE)
    target = free_path_point(spread, u, finger)
    target = target + np.float64(ds) * closing_direction(spread, u, finger)
    q = finger_ik_one(target, finger)
    # Beyond a joint limit (no finite solution): hold the limit in the direction of motion.
    limit = hi if ds > 0.0 else lo
    u_new = 0.75 * (q[1] + q[2]) if math.isfinite(q[0]) else limit
    saturated = (u_new >= hi and ds > 0.0) or (u_new <= lo and ds < 0.0)
    return min(max(u_new, lo), hi), bool(saturated)


__all__ = [
    "CELLS_PER_PAD",
    "N_TACTILE",
    "FingerCommand",
    "FingerControlError",
    "FingerForceControl",
    "FingerForceGains",
    "FingerState",
    "closing_direction",
    "finger_forces",
    "finger_spread",
    "free_path_point",
]
