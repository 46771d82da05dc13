"""The adaptive RCM loop of the paper's Fig. 9: measured shaft axis -> PI -> corrected IK target.

The planner assumes a tool-in-hand transform ``X_ET``; if the true one differs (a grasp error),
the commanded flange poses put the real shaft beside the fulcrum. An outer loop at
``1 / (decimation * control_period)`` (default 100 Hz) measures the shaft axis (point ``p`` and
unit direction ``x`` in W, e.g. from the tracker) and the RCM error vector from the shaft to the
fulcrum ``O_F`` (:func:`trocar.rcm.metrics.rcm_error_vector`),

    e_k = (I - x x^T)(O_F - p),

and runs a PI law on it, with an integral clamp (anti-windup) and an output clamp, both at
``max_correction``:

    I_k = clamp(I_{k-1} + k_i T e_k),   u_k = clamp(k_p e_k + I_k),   T = decimation * period.

**Correction.** ``u`` is an *aim point offset*: the desired tool is turned so that its shaft
passes through ``a = O_F + u`` instead of ``O_F``. With the planned tip ``p_T``, shaft direction
``d`` and the planned depth of the tip past the fulcrum ``h = (p_T - O_F) . d``, the tool is
rotated about the point ``c = p_T + max(L - h, 0) d`` on the planned shaft (``L``:
:attr:`RcmLoop.lever`), i.e. about the tip itself once the tip is at least ``L`` past the
fulcrum, by the minimal rotation ``S = Swing(d -> d')``, ``d' = (c - a) / |c - a|``:

    R_WT' = S R_WT,   p_T' = c + S (p_T - c),   X_BE' = X_WB^-1 X_WT' X_ET^-1,
    q_ref = ik_configuration(X_BE', psi, gc)   (the planned arm angle and configuration).

Only the part of ``u`` normal to ``d`` matters (``O_F + alpha d`` lies on the planned shaft).
Tip bound: for ``h >= L`` the commanded tip stays on the path (``p_T' = p_T``); for ``h < L`` it
moves by ``|p_T' - p_T| = 2 (L - h) sin(theta / 2) <= (L - h) theta`` with
``theta = angle(O_F - c, a - c) ~ |u| / L``, i.e. at most about ``|u| (L - h) / L`` (a pure
sideways shift at ``h = 0``, where the tip is at the fulcrum). The *real* tip then lies where the
grasp error puts it: ``|p_T,real - p_T| = |t|`` exactly for ``h >= L``, with ``t`` the true tip
in the assumed tip frame -- the loop neither adds to it nor can remove it (it sees the axis only).

**Closed-loop dynamics.** Near the fulcrum the real shaft moves with the aim point (gain 1 to
first order), so against a static grasp error ``e_0`` the plant is ``e_{k+1} = e_0 - u_k`` (a
correction computed at update k is seen at update k+1). Unclamped, this gives

    e_{k+1} = (1 - k_p - k_i T) e_k + k_p e_{k-1},   poles: z^2 - (1 - k_p - k_i T) z - k_p = 0,

and the error decays like ``rho^k`` per update with rho the largest pole modulus
(:meth:`RcmGains.decay`). For example ``k_p = 0.2``, ``k_i = 40 / s`` at 100 Hz give poles
0.690 and -0.290: the error falls tenfold in 6.2 updates (62 ms) on a rigid kinematic plant.
``k_i T = 1, k_p = 0`` would be dead-beat but passes tracker noise unfiltered. The defaults
(:class:`RcmGains`, :class:`RcmLoopOptions`) are the values the physics task runs with, measured
on the torque-controlled arm with a compliant grasp: integral only (``k_i = 10 / s``, a single
pole at 0.9, crossover near 10 rad/s, a quarter of the arm's ~40 rad/s tracking bandwidth), since
any proportional path feeds the 100 Hz updates into the ~16 Hz wobble of the instrument in the
fingers; see :class:`RcmLoopOptions` for what was measured.

**Fulcrum source.** ``"known"`` uses the given fulcrum. ``"estimated"`` keeps the last ``window``
measured axes and uses their least-squares nearest point (:func:`estimate_fulcrum`) once their
directions spread enough (smallest eigenvalue of ``mean(I - x x^T)`` at least
``min_spread^2``), and the given fulcrum as the prior until then (during a straight insertion the
axes are parallel and the estimate is undefined). ``"wall_force"`` takes the trocar point from the
measured force of the abdominal wall on the shaft at every update where the wall acts: the wall
pulls the shaft toward its trocar point with ``f = lambda (O_F - c)`` at the crossing ``c`` of
the measured shaft with the wall plane (through the current estimate, normal ``wall_normal``), so

    O_F^ = c + f / lambda,   filtered as   O <- O + (1 - exp(-T / smoothing_s)) (O_F^ - O),

an estimate without lag (``smoothing_s = 0``) that follows a patient who moves or breathes; where
the wall does not act the last estimate is kept. The estimate finds the point the real shaft
pivots about, which is the incision where the abdominal wall holds the shaft: it serves to steer
the commanded pivot onto the real one when the incision is not exactly where it was registered.

**Measured tool in hand** (``tool_bandwidth > 0``). The PI law above assumes a *static* grasp
error; a compliant grasp keeps changing (the instrument creeps and turns between the fingers), so
the integral chases a moving target and its clamp ends the correction. With this option the loop
also re-measures the tool-in-hand transform at every update from the measured tool pose
``X_WT`` (a tracker) and the joints ``q_m`` measured when the tracker measured (the arm's own
kinematics, so the tracker's latency does not enter), ``X_ET,m = (X_WB fk(q_m))^-1 X_WT``, and
tracks it with :class:`~trocar.control.tool_estimate.ToolEstimate` (a rate-limited alpha-beta
filter of bandwidth ``tool_bandwidth``, run on the tracked frame; above ``tool_noise_floor`` of
measured tracker noise it runs first order at the bandwidth that minimises its lag behind the
grasp's creep ``tool_creep`` plus the noise it passes). The corrected flange target is then solved
with the estimate instead of the planner's transform,

    X_BE' = X_WB^-1 X_WT' X_ET^^-1,

so the *planned* tool pose ``X_WT'`` (the aim-point swing above on top, if the PI gains are not
zero) is what the real tool reaches when the arm reaches the reference. ``X_ET,m`` does not depend
on where the arm is (both poses are measured), so the arm's tracking lag does not enter this
path for a rigid grasp: it is a feedforward of the measured grasp, not a loop around the arm. A
*compliant* grasp closes a loop through the hand (the arm's motion shakes the instrument between
the fingers, which the tracker sees), so ``w`` must stay well below the grasp's resonance and the
arm's tracking bandwidth. What remains is the arm's tracking error and the estimate's lag behind a
creep that changes its rate; the PI law (best integral only, ``kp = 0``, on a compliant grasp)
removes the slow part of it.

**Error source.** The PI law measures the RCM error of the tracked shaft (``"tracker"``), of the
shaft that the joints measured at the tick and the estimate put in place, ``X_WB fk(q) X_ET^``
(``"kinematics"``: the tracker's noise then enters only through the estimate, and the PI law
corrects the arm's tracking error from its noise-free joint sensors), or (``"adaptive"``) of
both, weighted by the square of the estimate's trust ``f = min(f_p, f_r)`` in the tracker
(:attr:`~trocar.control.tool_estimate.ToolEstimate.trust`),

    e = e_kin + f^2 (e_tracker - e_kin),

an inverse-variance weight (``f^2`` is the floor's variance over the tracker's): the tracked
shaft's error, operation for operation, while the tracker's residuals stay below the noise floor
(``f = 1``), and the kinematic one for a noisy tracker (0.25 mm / 0.1 deg: ``f^2 ~ 2e-3``, so the
PI law's 10/s act on its noise at about 0.02/s).

Switched off (``enabled=False``) the loop returns the planned reference unchanged and only logs
the measured error.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.control.rcm_options import RcmGains, RcmLoopOptions
from trocar.control.tool_estimate import ToolEstimate
from trocar.errors import TrocarError
from trocar.geometry import single
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.se3 import invert_pose
from trocar.kinematics import fk, ik_configuration
from trocar.rcm.frames import DirectionError
from trocar.rcm.fulcrum import estimate_fulcrum


@dataclass(frozen=True, slots=True)
class RcmStep:
    """One control tick of the loop.

    Attributes:
        q: Joint reference to track (7,) [rad].
        error: Last measured RCM error vector, shaft to fulcrum (3,) [m] in W.
        e_rcm: Its norm [m].
        correction: Aim offset ``u`` in use (3,) [m] in W (zero when off).
        fulcrum: Fulcrum in use, known or estimated (3,) [m] in W.
        updated: Whether this tick ran an outer-loop update (measurement and PI).
        success: False where the corrected pose had no IK solution; ``q`` is then the plan.
    """

    q: FloatArray
    error: FloatArray
    e_rcm: float
    correction: FloatArray
    fulcrum: FloatArray
    updated: bool
    success: bool


class RcmLoop:
    """The adaptive RCM loop (paper Fig. 9) between the planner and the joint controller.

    Call :meth:`step` every control tick with the planned joint reference and the latest
    measured shaft axis; it updates the PI law every ``decimation`` ticks (the first call
    included) and corrects every tick's reference with the correction in use.

    Args:
        X_WB: Robot base pose in W (4, 4).
        X_ET: Tool-in-hand transform the planner used (4, 4) (tip frame, z along the shaft).
        fulcrum: Known (or prior) fulcrum in W (3,) [m].
        options: Gains, rates and switches; default :class:`RcmLoopOptions` (the running values).
        X_TM: The frame the tracker measures (its noise is about its origin) in the tool frame
            (4, 4); default the tool frame. The tool-in-hand estimate filters that frame.
    """

    def __init__(
        self,
        *,
        X_WB: npt.ArrayLike,
        X_ET: npt.ArrayLike,
        fulcrum: npt.ArrayLike,
        options: RcmLoopOptions | None = None,
        X_TM: npt.ArrayLike | None = None,
    ) -> None:
        """Take the options and start with zero correction."""
        o = options or RcmLoopOptions()
        self.options = o
        self.X_WB = as_float_array(X_WB, "X_WB", trailing=(4, 4)).reshape(4, 4)
        self.X_ET = as_float_array(X_ET, "X_ET", trailing=(4, 4)).reshape(4, 4)
        self.prior = as_float_array(fulcrum, "fulcrum", trailing=(3,)).reshape(3)
        self.gains = o.gains
        self.enabled = o.enabled
        self.fulcrum_source = o.fulcrum_source
        self.decimation = o.decimation
        self.period = o.decimation * o.control_period
        self.min_spread = float(o.min_spread)
        self.lever = float(o.lever)
        self.tool_bandwidth = float(o.tool_bandwidth)
        self.tool_rate = (float(o.tool_rate[0]), float(o.tool_rate[1]))
        self.tool_lead = float(o.tool_lead)
        self.hold_offset = bool(o.hold_offset)
        self.control_period = float(o.control_period)
        self.error_source = o.error_source
        self.tool_filter = o.tool_filter
        self.tool = ToolEstimate(self.X_ET, o.tool_options(), self.period, X_TM)
        self._X_BW = invert_pose(self.X_WB)
        self._X_TE = invert_pose(self.X_ET)
        self._axes: deque[tuple[FloatArray, FloatArray]] = deque(maxlen=o.window)
        normal = _unit(_checked(o.wall_normal, "wall_normal", (3,)), "wall_normal")
        self._wall = (normal, float(o.wall_stiffness))
        self._blend = 1.0 - float(np.exp(-self.period / o.smoothing_s)) if o.smoothing_s else 1.0
        self.reset()

    def reset(self) -> None:
        """Zero the PI state, forget the measured axes and restart the tick count."""
        self._tick = 0
        self._last_update: int | None = None
        self._last_stamp: int | None = None
        self._T = self.period
        self._integral = np.zeros(3)
        self._u = np.zeros(3)
        self._error = np.zeros(3)
        self._e_rcm = 0.0
        self._fulcrum = self.prior.copy()
        self._axes.clear()
        self.tool.reset()
        self._dq = np.zeros(7)

    @property
    def tool_in_hand(self) -> FloatArray:
        """The tool-in-hand transform the correction uses (4, 4): the estimate, else ``X_ET``."""
        return self.tool.X_ET

    @property
    def fulcrum(self) -> FloatArray:
        """The fulcrum in use (3,) [m] in W: the known one, or the latest estimate."""
        return self._fulcrum.copy()

    def step(
        self,
        q_plan: npt.ArrayLike,
        *,
        psi: float,
        gc: npt.ArrayLike,
        axis_point: npt.ArrayLike,
        axis_direction: npt.ArrayLike,
        tool_pose: npt.ArrayLike | None = None,
        q_measured: npt.ArrayLike | None = None,
        wall_force: npt.ArrayLike | None = None,
        measured: bool = True,
        age_ticks: int = 0,
        q_now: npt.ArrayLike | None = None,
    ) -> RcmStep:
        """Advance one control tick: maybe update the PI law, then correct the reference.

        Args:
            q_plan: Planned joint reference of this tick (7,) [rad].
            psi: Planned arm angle of this tick [rad].
            gc: Global configuration signs of the plan (3,).
            axis_point: Measured point on the shaft axis (3,) [m] in W.
            axis_direction: Measured shaft direction toward the tip (3,) in W.
            tool_pose: Measured tool (tip frame) pose ``X_WT`` (4, 4) [m]; with ``q_measured``
                it updates the tool-in-hand estimate when ``tool_bandwidth > 0``.
            q_measured: Measured joint positions of this tick (7,) [rad].
            wall_force: Measured force of the wall on the shaft (3,) [N] in W, where the wall
                acts (None: it does not); used by ``fulcrum_source = "wall_force"``.
            measured: False where the tracker sees nothing (its pose is stale): the update is
                skipped and the correction in use is held.
            age_ticks: How many control ticks before this one the tracker measured
                ``axis_point``, ``axis_direction`` and ``tool_pose`` (its time stamp; 0 for a
                tracker that measures every tick). An update needs a measurement newer than the
                last update's (a slower tracker's held sample is not used twice) and runs with
                the time between the two measurements as its period (see
                :meth:`_due`).
            q_now: The joints measured at this tick (7,) [rad] (default ``q_measured``): the
                shaft of ``error_source = "kinematics"``.

        Returns:
            The reference to track and the logged error.
        """
        q = _checked(q_plan, "q_plan", (7,))
        updated = measured and self._due(age_ticks)
        self._tick += 1
        if updated and self.fulcrum_source == "wall_force" and wall_force is not None:
            self._track_wall(
                _checked(axis_point, "axis_point", (3,)),
                _unit(_checked(axis_direction, "axis_direction", (3,)), "axis_direction"),
                _checked(wall_force, "wall_force", (3,)),
            )
        if updated:
            self._update_tool_from(tool_pose, q_measured)
            trust = min(self.tool.trust) ** 2 if self.error_source == "adaptive" else 0.0
            if self.error_source == "tracker" or trust >= 1.0:
                self._update(
                    _checked(axis_point, "axis_point", (3,)),
                    _unit(_checked(axis_direction, "axis_direction", (3,)), "axis_direction"),
                )
            else:
                now = q_measured if q_now is None else q_now
                if now is None:
                    raise TrocarError(
                        f"error_source {self.error_source!r} needs q_now or q_measured"
                    )
                X_WT = self.X_WB @ fk(_checked(now, "q_now", (7,))) @ self.tool.X_ET
                blend = None
                if self.error_source == "adaptive":
                    blend = (
                        trust,
                        _checked(axis_point, "axis_point", (3,)),
                        _unit(_checked(axis_direction, "axis_direction", (3,)), "axis_direction"),
                    )
                self._update(X_WT[:3, 3], X_WT[:3, 2], blend)
        success = True
        if self.enabled and self.hold_offset:
            if updated:
                corrected = self._correct(q, psi, gc)
                success = bool(np.isfinite(corrected).all())
                if success:
                    self._dq = corrected - q
            q = q + self._dq
        elif self.enabled:
            corrected = self._correct(q, psi, gc)
            success = bool(np.isfinite(corrected).all())
            q = corrected if success else q
        return RcmStep(
            q=np.array(q),
            error=self._error.copy(),
            e_rcm=self._e_rcm,
            correction=self._u.copy(),
            fulcrum=self._fulcrum.copy(),
            updated=updated,
            success=success,
        )

    def _due(self, age_ticks: int) -> bool:
        """Whether this tick updates, and if so note it and set the update's period ``_T``.

        An update is due at least ``decimation`` ticks after the last one, once the tracker has
        a measurement newer than the last update's (its stamp ``tick - age_ticks``). Its period
        is the time between the two measurements (``decimation * control_period`` for a tracker
        that measures every tick: the updates run every ``decimation`` ticks, the first call
        included, as with a fixed schedule).
        """
        stamp = self._tick - int(age_ticks)
        last, previous = self._last_update, self._last_stamp
        if last is not None and self._tick - last < self.decimation:
            return False
        if previous is not None and stamp <= previous:
            return False
        ticks = self.decimation if previous is None else stamp - previous
        self._T = self.period if ticks == self.decimation else ticks * self.control_period
        self._last_update, self._last_stamp = self._tick, stamp
        return True

    def _update(
        self,
        p: FloatArray,
        x: FloatArray,
        blend: tuple[float, FloatArray, FloatArray] | None = None,
    ) -> None:
        """Measure the error of the shaft ``(p, x)`` and run the PI law on it.

        ``blend = (f, p', x')``: the error measured is ``e + f (e' - e)``, with ``e'`` that of the
        shaft ``(p', x')``.
        """
        if self.fulcrum_source == "estimated":
            self._axes.append((p, x))
            directions = np.array([d for _, d in self._axes])
            P = np.eye(3) - directions[:, :, None] * directions[:, None, :]
            if len(self._axes) >= 2 and np.linalg.eigvalsh(P.mean(axis=0))[0] >= self.min_spread**2:
                self._fulcrum = estimate_fulcrum(np.array([q for q, _ in self._axes]), directions)
        # rcm_error_vector(self._fulcrum, p, x) on one axis, operation for operation.
        x = x / single.norm_last(x)
        v = self._fulcrum - p
        self._error = v - float(np.einsum("...i,...i->...", v, x)) * x
        if blend is not None:
            f, p2, x2 = blend
            v2 = self._fulcrum - p2
            other = v2 - float(v2 @ x2) * x2
            self._error = self._error + f * (other - self._error)
        self._e_rcm = single.norm(self._error)
        if self.enabled:
            g = self.gains
            self._integral = _clamp(self._integral + g.ki * self._T * self._error, g.max_correction)
            self._u = _clamp(g.kp * self._error + self._integral, g.max_correction)

    def _track_wall(self, p: FloatArray, x: FloatArray, force: FloatArray) -> None:
        normal, stiffness = self._wall
        along = float(x @ normal)
        if abs(along) < 1e-6 or stiffness <= 0.0:
            return
        crossing = p + float((self._fulcrum - p) @ normal) / along * x
        target = crossing + force / stiffness
        self._fulcrum = self._fulcrum + self._blend * (target - self._fulcrum)

    def _update_tool_from(
        self, tool_pose: npt.ArrayLike | None, q_measured: npt.ArrayLike | None
    ) -> None:
        """Update the tool-in-hand estimate from a measured pose, where it runs."""
        if self.enabled and self.tool_bandwidth > 0.0 and tool_pose is not None:
            if q_measured is None:
                raise TrocarError("tool_pose needs q_measured (the flange it is measured from)")
            self._update_tool(
                _checked(tool_pose, "tool_pose", (4, 4)), _checked(q_measured, "q_measured", (7,))
            )

    def _update_tool(self, X_WT: FloatArray, q: FloatArray) -> None:
        self.tool.update(single.inverse(self.X_WB @ fk(q)) @ X_WT, self._T)

    def _tool_ahead(self) -> FloatArray:
        """``X_ET^^-1`` extrapolated with its rate from its measurement to now plus the lead."""
        since = 0 if self._last_stamp is None else self._tick - 1 - self._last_stamp
        return self.tool.ahead(since * self.control_period + self.tool_lead)

    def _correct(self, q: FloatArray, psi: float, gc: npt.ArrayLike) -> FloatArray:
        X_WT = self.X_WB @ fk(q) @ self.X_ET
        R, tip = X_WT[:3, :3], X_WT[:3, 3]
        d = R[:, 2]
        h = float((tip - self._fulcrum) @ d)
        c = tip + max(self.lever - h, 0.0) * d
        S = _swing(d, _unit(c - (self._fulcrum + self._u), "shaft direction"))
        X_WT_new = single.pose(S @ R, c + S @ (tip - c))
        return ik_configuration(self._X_BW @ X_WT_new @ self._tool_ahead(), psi, gc)


def _clamp(v: FloatArray, limit: float) -> FloatArray:
    """``v`` scaled down to norm ``limit`` if longer."""
    norm = single.norm(v)
    return v if norm <= limit else v * (limit / norm)


def _checked(value: npt.ArrayLike, name: str, shape: tuple[int, ...]) -> FloatArray:
    """``value`` as a finite float64 array of ``shape`` (``as_float_array``'s errors if not)."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape or not np.isfinite(array).all():
        return as_float_array(value, name, trailing=shape).reshape(shape)
    return array


def _unit(v: FloatArray, name: str) -> FloatArray:
    """``trocar.rcm.frames.unit(v, name)`` of one vector (3,)."""
    length = single.norm_last(v)
    if length < 1e-12:
        raise DirectionError(f"{name} must be a nonzero vector, got a norm below 1e-12")
    return v / length


def _swing(u: FloatArray, d: FloatArray) -> FloatArray:
    """``trocar.rcm.frames.swing(u, d)`` of one pair of unit vectors (3,)."""
    c = np.einsum("...i,...i->...", u, d)
    if c <= -1.0 + 1e-9:
        raise DirectionError("the swing rotation is undefined for opposite directions")
    K = single.skew(single.cross(u, d))
    return np.asarray(np.eye(3) + K + (K @ K) / (1.0 + c))


__all__ = ["RcmGains", "RcmLoop", "RcmLoopOptions", "RcmStep"]
