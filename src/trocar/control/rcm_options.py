"""The options of the adaptive RCM loop (:mod:`trocar.control.rcm_loop`): PI gains and switches.

:class:`RcmGains` holds the PI law's gains and its closed-loop poles on a rigid kinematic plant;
:class:`RcmLoopOptions` everything else that configures an :class:`~trocar.control.rcm_loop.RcmLoop`
(the outer loop's rate, the fulcrum source, the tool-in-hand estimate's filter and the error
source), validated, with the defaults the physics task runs with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from trocar.control.tool_estimate import CREEP, NOISE_FLOOR, ToolEstimateOptions
from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray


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
        fulcrum_source: ``"known"`` or ``"estimated"`` (see :mod:`trocar.control.rcm_loop`).
        decimation: Control ticks per outer update (>= 1); 10 at 1 kHz is a 100 Hz loop.
        control_period: Control tick period [s].
        window: Number of recent axes the fulcrum is estimated from (>= 2).
        min_spread: Angular spread of those axes the estimate needs [rad].
        lever: Smallest distance ``L`` of the rotation centre past the fulcrum [m] (> 0).
        tool_bandwidth: Bandwidth of the measured tool-in-hand estimate [rad/s] (>= 0; 0: the
            planner's ``X_ET`` is used throughout); see :mod:`trocar.control.tool_estimate`.
            8 rad/s is a fifth of the arm's tracking bandwidth.
        tool_rate: Largest speed of that estimate, (tip [m/s], rotation [rad/s]) (> 0).
        tool_lead: How far ahead the correction extrapolates the estimate with its rate [s]
            (>= 0), on top of the time since its update (e.g. the arm's tracking lag).
        wall_normal: Normal of the wall plane for ``fulcrum_source = "wall_force"`` (3,).
        wall_stiffness: The wall's stiffness lambda [N/m] for that source (> 0).
        smoothing_s: Time constant of that estimate's filter [s] (>= 0; 0: none).
        error_source: Which shaft the PI law measures the RCM error of: ``"tracker"`` (the
            tracked axis), ``"kinematics"`` (the shaft that the measured joints of the tick and
            the tool-in-hand estimate put in place, ``X_WB fk(q) X_ET^``) or ``"adaptive"``
            (default: the two weighted by the estimate's trust in the tracker; see the module
            docstring). With a noisy tracker the kinematic shaft keeps the tracker's noise out
            of the PI law: the noise then passes only through the tool-in-hand estimate, while
            the PI law corrects the arm's tracking error from its noise-free joint sensors.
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
        tool_noise_floor: Tracker noise per axis (position [m], rotation [rad]) up to which the
            tool-in-hand estimate runs at its full bandwidth; above it the bandwidth falls in
            inverse proportion (:class:`~trocar.control.tool_estimate.ToolEstimate`); None: a
            fixed bandwidth.
        tool_noise_time_s: Time constant of the estimate's running noise measurement [s].
        tool_creep: The grasp's creep rate per axis (position [m/s], rotation [rad/s]) that sets
            the estimate's bandwidth above the noise floor; None: the floor over the noise
            (:class:`~trocar.control.tool_estimate.ToolEstimateOptions`).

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
    error_source: Literal["tracker", "kinematics", "adaptive"] = "adaptive"
    tool_filter: Literal["alpha_beta", "first_order"] = "alpha_beta"
    tool_noise_floor: tuple[float, float] | None = NOISE_FLOOR
    tool_noise_time_s: float = 2.0
    tool_creep: tuple[float, float] | None = CREEP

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
        self.tool_options()
        if not (np.isfinite(self.min_spread) and self.min_spread > 0.0):
            raise TrocarError(f"min_spread must be a finite angle > 0 [rad], got {self.min_spread}")
        if self.fulcrum_source not in ("known", "estimated", "wall_force"):
            raise TrocarError(
                "fulcrum_source must be 'known', 'estimated' or 'wall_force', got "
                f"{self.fulcrum_source}"
            )
        if not (np.isfinite(self.smoothing_s) and self.smoothing_s >= 0.0):
            raise TrocarError(f"smoothing_s must be a finite value >= 0, got {self.smoothing_s}")
        if self.error_source not in ("tracker", "kinematics", "adaptive"):
            raise TrocarError(
                "error_source must be 'tracker', 'kinematics' or 'adaptive', got "
                f"{self.error_source}"
            )

    def tool_options(self) -> ToolEstimateOptions:
        """The tool-in-hand estimate's options (validated there)."""
        return ToolEstimateOptions(
            bandwidth=self.tool_bandwidth,
            rate=self.tool_rate,
            filter=self.tool_filter,
            noise_floor=self.tool_noise_floor,
            noise_time_s=self.tool_noise_time_s,
            creep=self.tool_creep,
        )


__all__ = ["RcmGains", "RcmLoopOptions"]
