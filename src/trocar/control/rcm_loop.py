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
``X_WT`` (a tracker) and the measured joints ``q_m`` (the arm's own kinematics),

    X_ET,m = (X_WB fk(q_m))^-1 X_WT,

and tracks it with a rate-limited alpha-beta estimate ``X_ET^`` (position and rate, so a grasp
that creeps at a steady rate is followed without lag): per update, with the prediction
``X_ET^- = X_ET^ exp(v T)`` and the residual ``r = log(X_ET^-^-1 X_ET,m)`` (tip position in E and
rotation vector in T, taken separately),

    X_ET^ <- X_ET^ exp(clamp(v T + a r)),   v <- clamp(v + b r / T),
    a = 1 - p^2,   b = (1 - p)^2,   p = exp(-w T),

a double pole at ``p`` (``w = tool_bandwidth`` [rad/s]); the clamps are ``tool_rate = (tip speed
[m/s], angular speed [rad/s])`` on the rate and on each update's step. The corrected flange
target is then solved with the estimate instead of the planner's transform,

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

Switched off (``enabled=False``) the loop returns the planned reference unchanged and only logs
the measured error.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry import single
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.se3 import invert_pose
from trocar.geometry.so3 import rotation_vector
from trocar.kinematics import fk, ik_configuration
from trocar.rcm.frames import DirectionError
from trocar.rcm.fulcrum import estimate_fulcrum


@dataclass(frozen=True, slots=True)
class RcmGains:
    """Gains of the PI law on the RCM error vector.

    Attributes:
        kp: Proportional gain [-] (metres of aim offset per metre of error).
        ki: Integral gain [1/s].
        max_correction: Clamp of the integral and of the output ``|u|`` [m].
    """

    kp: float = 0.0
    ki: float = 10.0
    max_correction: float = 0.005

    def __post_init__(self) -> None:
        """Reject negative or non-finite gains."""
        for name in ("kp", "ki", "max_correction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise TrocarError(f"RCM gain {name} must be a finite value >= 0, got {value}")

    def poles(self, period: float) -> FloatArray:
        """Closed-loop poles of ``z^2 - (1 - kp - ki T) z - kp`` for an update period T [s]."""
        return np.asarray(np.roots([1.0, -(1.0 - self.kp - self.ki * period), -self.kp]))

    def decay(self, period: float) -> float:
        """Predicted error ratio per update, the largest pole modulus [-] (< 1: stable)."""
        return float(np.max(np.abs(self.poles(period))))


@dataclass(frozen=True, slots=True)
class RcmLoopOptions:
    """Everything that configures an :class:`RcmLoop`; the defaults are the running values.

    The defaults are what the physics task runs with, measured on rp3b and port_F2 (seed 0,
    torque-controlled arm, instrument held by the fingers' friction): pivoting RCM mean / max and
    still mean [um] were rp3b 0.104 / 0.62 / 0.15 with a 4 rad/s tool estimate, 0.056 / 0.32 /
    0.049 at 8 rad/s and 0.041 / 0.22 / 0.026 at 12; port_F2 1.68 / 6.9 / 2.2 at 4, 0.92 / 5.0 /
    1.0 at 8, 0.74 / 5.3 / 0.75 at 12. Gains ``kp 0.2, ki 40/s`` diverge in the first 0.1 s of the
    insertion; any proportional path (kp 0.1) feeds the updates into the ~16 Hz wobble of the
    instrument in the compliant grasp near the elbow singularity at the start of the insertion;
    ki 20/s swung port_F2's shaft 3 mm off the port there and ki 5/s doubles the pivoting error.
    With the 0.02 m lever a 1 mm error at the start of the insertion (tip 0.05 m above the port)
    turned the tool by 0.05 rad and swung the flange 25 mm.

    Attributes:
        gains: PI gains (default :class:`RcmGains`: integral only, 10/s, 5 mm clamp).
        enabled: Whether the loop corrects the reference (False: it only logs the error).
        fulcrum_source: ``"known"`` or ``"estimated"`` (see the module docstring).
        decimation: Control ticks per outer update (>= 1); 10 at 1 kHz is a 100 Hz loop.
        control_period: Control tick period [s].
        window: Number of recent axes the fulcrum is estimated from (>= 2).
        min_spread: Angular spread of those axes the estimate needs [rad].
        lever: Smallest distance ``L`` of the rotation centre past the fulcrum [m] (> 0).
        tool_bandwidth: Bandwidth of the measured tool-in-hand estimate [rad/s] (>= 0; 0: the
            planner's ``X_ET`` is used throughout). See the module docstring. 8 rad/s is a fifth
            of the arm's tracking bandwidth.
        tool_rate: Largest speed of that estimate, (tip [m/s], rotation [rad/s]) (> 0).
        tool_lead: How far ahead the correction extrapolates the estimate with its rate [s]
            (>= 0), on top of the time since its update (e.g. the arm's tracking lag).
        wall_normal: Normal of the wall plane for ``fulcrum_source = "wall_force"`` (3,).
        wall_stiffness: The wall's stiffness lambda [N/m] for that source (> 0).
        smoothing_s: Time constant of that estimate's filter [s] (>= 0; 0: none).
        error_source: Which shaft the PI law measures the RCM error of: ``"tracker"`` (the
            tracked axis, default) or ``"kinematics"`` (the shaft that the measured joints of
            the tick and the tool-in-hand estimate put in place, ``X_WB fk(q) X_ET^``). With a
            noisy tracker the latter keeps the tracker's noise out of the PI law: the noise
            then passes only through the tool-in-hand estimate, whose ``tool_bandwidth`` sets
            how much, while the PI law corrects the arm's tracking error from its noise-free
            joint sensors at its full gain.
        tool_filter: The tool-in-hand estimate's filter: ``"alpha_beta"`` (position and rate,
            default; follows a steady creep without lag) or ``"first_order"`` (position only,
            ``X_ET^ <- X_ET^ exp((1 - p) r)``, a single pole at ``p``: for the same bandwidth
            it passes about 2.5 times less of a noisy tracker's variance, ``w T / 2`` against
            ``1.25 w T`` per sample, and lags a creep of rate ``c`` by ``c / w``).
        hold_offset: True (default): the IK is solved at the updates only, for that tick's
            planned reference, and the joint offset ``q_ref - q_plan`` it gives is added to the
            planned references until the next update (a 100 Hz outer loop handing a correction
            to the 1 kHz joint controller; 10 times less work). Between updates the held offset
            differs from a fresh solve by about the offset times the plan's progress over the
            lever (0.2 mm per 10 ms at 20 mm/s): negligible for the micrometre corrections of a
            good grasp. False: every tick's planned reference is corrected by its own IK solve.

    Raises:
        TrocarError: Invalid decimation, period, window, spread, lever or tool options.
    """

    gains: RcmGains = field(default_factory=RcmGains)
    enabled: bool = True
    fulcrum_source: Literal["known", "estimated", "wall_force"] = "known"
    decimation: int = 10
    control_period: float = 1e-3
    window: int = 50
    min_spread: float = float(np.deg2rad(2.0))
    lever: float = 0.1
    tool_bandwidth: float = 8.0
    tool_rate: tuple[float, float] = (0.01, 0.05)
    tool_lead: float = 0.0
    hold_offset: bool = True
    wall_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    wall_stiffness: float = 500.0
    smoothing_s: float = 0.0
    error_source: Literal["tracker", "kinematics"] = "tracker"
    tool_filter: Literal["alpha_beta", "first_order"] = "alpha_beta"

    @property
    def period_s(self) -> float:
        """Period of the outer updates, ``decimation * control_period`` [s]."""
        return self.decimation * self.control_period

    def __post_init__(self) -> None:
        """Validate every option (one message naming the option and what is allowed)."""
        if self.decimation < 1 or self.window < 2:
            raise TrocarError(
                f"need decimation >= 1 and window >= 2, got {self.decimation}, {self.window}"
            )
        if not (np.isfinite(self.tool_lead) and self.tool_lead >= 0.0):
            raise TrocarError(f"tool_lead must be a finite value >= 0 [s], got {self.tool_lead}")
        for name in ("control_period", "lever"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise TrocarError(f"{name} must be a finite value > 0, got {value}")
        if not (np.isfinite(self.tool_bandwidth) and self.tool_bandwidth >= 0.0):
            raise TrocarError(
                f"tool_bandwidth must be a finite value >= 0, got {self.tool_bandwidth}"
            )
        rate = self.tool_rate
        if len(rate) != 2 or not all(np.isfinite(r) and r > 0.0 for r in rate):
            raise TrocarError(f"tool_rate must be two finite values > 0, got {rate}")
        if not (np.isfinite(self.min_spread) and self.min_spread > 0.0):
            raise TrocarError(f"min_spread must be a finite angle > 0 [rad], got {self.min_spread}")
        if self.fulcrum_source not in ("known", "estimated", "wall_force"):
            raise TrocarError(
                "fulcrum_source must be 'known', 'estimated' or 'wall_force', got "
                f"{self.fulcrum_source}"
            )
        if not (np.isfinite(self.smoothing_s) and self.smoothing_s >= 0.0):
            raise TrocarError(f"smoothing_s must be a finite value >= 0, got {self.smoothing_s}")
        if self.tool_filter not in ("alpha_beta", "first_order"):
            raise TrocarError(
                f"tool_filter must be 'alpha_beta' or 'first_order', got {self.tool_filter}"
            )
        if self.error_source not in ("tracker", "kinematics"):
            raise TrocarError(
                f"error_source must be 'tracker' or 'kinematics', got {self.error_source}"
            )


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
    """

    def __init__(
        self,
        *,
        X_WB: npt.ArrayLike,
        X_ET: npt.ArrayLike,
        fulcrum: npt.ArrayLike,
        options: RcmLoopOptions | None = None,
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
        self._ab = self._coefficients(self.period)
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
        self._X_ET_hat = self.X_ET.copy()
        self._tool_v = np.zeros(6)
        self._dq = np.zeros(7)

    @property
    def tool_in_hand(self) -> FloatArray:
        """The tool-in-hand transform the correction uses (4, 4): the estimate, else ``X_ET``."""
        return self._X_ET_hat.copy()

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
        if updated and self.error_source == "kinematics":
            self._update_tool_from(tool_pose, q_measured)
            now = q_measured if q_now is None else q_now
            if now is None:
                raise TrocarError("error_source 'kinematics' needs q_now or q_measured")
            X_WT = self.X_WB @ fk(_checked(now, "q_now", (7,))) @ self._X_ET_hat
            self._update(X_WT[:3, 3], X_WT[:3, 2])
        elif updated:
            self._update(
                _checked(axis_point, "axis_point", (3,)),
                _unit(_checked(axis_direction, "axis_direction", (3,)), "axis_direction"),
            )
            self._update_tool_from(tool_pose, q_measured)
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

    def _update(self, p: FloatArray, x: FloatArray) -> None:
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
        X_ET = single.inverse(self.X_WB @ fk(q)) @ X_WT
        hat, v, T = self._X_ET_hat, self._tool_v, self._T
        a, b = self._ab if self.period == T else self._coefficients(T)
        limits = self.tool_rate
        R_pred = _exp(hat[:3, :3], v[3:] * T)
        residual = np.concatenate(
            [X_ET[:3, 3] - (hat[:3, 3] + v[:3] * T), rotation_vector(R_pred.T @ X_ET[:3, :3])]
        )
        step = v * T + a * residual
        for part, limit in zip((slice(0, 3), slice(3, 6)), limits, strict=True):
            step[part] = _clamp(step[part], limit * T)
            v[part] = _clamp(v[part] + b * residual[part] / T, limit)
        self._X_ET_hat = single.pose(_exp(hat[:3, :3], step[3:]), hat[:3, 3] + step[:3])

    def _coefficients(self, T: float) -> tuple[float, float]:
        """The estimate's gains ``(a, b)`` for an update period ``T`` [s]."""
        pole = float(np.exp(-self.tool_bandwidth * T))
        if self.tool_filter == "first_order":
            return 1.0 - pole, 0.0
        return 1.0 - pole**2, (1.0 - pole) ** 2

    def _tool_ahead(self) -> FloatArray:
        """``X_ET^^-1`` extrapolated with its rate from its measurement to now plus the lead."""
        if not np.any(self._tool_v):
            return single.inverse(self._X_ET_hat)
        since = 0 if self._last_stamp is None else self._tick - 1 - self._last_stamp
        dt = since * self.control_period + self.tool_lead
        hat, v = self._X_ET_hat, self._tool_v
        return single.inverse(single.pose(_exp(hat[:3, :3], v[3:] * dt), hat[:3, 3] + v[:3] * dt))

    def _correct(self, q: FloatArray, psi: float, gc: npt.ArrayLike) -> FloatArray:
        X_WT = self.X_WB @ fk(q) @ self.X_ET
        R, tip = X_WT[:3, :3], X_WT[:3, 3]
        d = R[:, 2]
        h = float((tip - self._fulcrum) @ d)
        c = tip + max(self.lever - h, 0.0) * d
        S = _swing(d, _unit(c - (self._fulcrum + self._u), "shaft direction"))
        X_WT_new = single.pose(S @ R, c + S @ (tip - c))
        return ik_configuration(self._X_BW @ X_WT_new @ self._tool_ahead(), psi, gc)


def _exp(R: FloatArray, w: FloatArray) -> FloatArray:
    """``R exp([w]x)``: ``R`` turned by the rotation vector ``w`` [rad] in its own frame."""
    angle = single.norm(w)
    return R @ single.axis_angle(w / angle, angle) if angle > 0.0 else R.copy()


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
