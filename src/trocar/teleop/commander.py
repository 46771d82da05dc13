"""From the surgeon's hand to a tip target: motion scaling, clutch, tremor filter, body limits.

The master (a browser's transform handle, buttons, or code) gives positions ``p_M`` in W [m].
While the clutch is engaged, the tip target follows the master's displacement since engagement
scaled by ``scale`` (1:3 by default): ``r = r_0 + scale (p_M - p_M0)``; while it is released the
master moves freely and, on engaging again, both anchors are taken anew (the tip does not jump).
The raw target is kept within the path-validation limits of the body
(:mod:`trocar.rcm.paths.validation`: in the port frame {F}, ``z <= -min_depth`` below the port
plane and ``|p_F| <= max_insertion`` from the trocar point) and passed through the tremor filter,
a critically damped third-order low-pass of cutoff ``tremor_hz`` (a triple pole at ``-w``: a
first-order stage into a second-order one, so that the target's acceleration stays continuous
and a step of the master gives a jerk-bounded motion)::

    u' = w (r - u),    s'' = w^2 (u - s) - 2 w s',    w = 2 pi tremor_hz

integrated every control period. Physiological tremor (8-12 Hz) is attenuated by
``(1 + (f / tremor_hz)^2)^(-3/2)``: 1/130-1/450 at the default 2 Hz. The filtered target ``s``
is then followed by a jerk-limited online trajectory (Ruckig, re-planned every period, each axis
within ``max_speed``, ``max_acceleration`` and ``max_jerk``): the tip target the arm tracks.
Its acceleration and jerk bound how far the shaft leaves the trocar point while the tip moves:
the instrument gives a little in the hand and the arm's joints lag a little. On rp3b in physics
(shaft distance measured on the simulated instrument, `trocar bench teleop --no-live`), with the
hand's motors holding (:mod:`trocar.sim.finger_hold`), presses of 1 mm along x, y and z at
0.05 m/s^2, 5 m/s^3 and 6 Hz left the shaft 4.2, 0.74 and 0.92 um off the port (20, 3.1 and
0.8 um with the soft grasp of the servos alone). The defaults (2 Hz, 0.02 m/s^2, 1 m/s^3) reach
0.1 mm of a 1 mm step in 132 ms and keep the shaft within 0.49 um (0.84 um on a 3 mm move, whose
error peaks near its top speed); 0.03 m/s^2 with 1.5 m/s^3 took 124 ms for 0.55 um, but 1.01 um
on the 3 mm move (at 7.3 mm/s); 3 Hz with 0.03 m/s^2 and 1.5 m/s^3 99 ms for 0.94 um.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from ruckig import InputParameter, OutputParameter, Result, Ruckig

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray


@dataclass(frozen=True)
class TeleopOptions:
    """Settings of the teleoperation.

    Attributes:
        scale: Tip displacement per master displacement (1/3: motion scaling 1:3).
        tremor_hz: Cutoff of the tremor filter [Hz].
        max_speed: Largest tip-target speed along each axis [m/s].
        max_acceleration: Largest tip-target acceleration along each axis [m/s^2].
        max_jerk: Largest tip-target jerk along each axis [m/s^3].
        min_depth: Margin of the tip below the port plane [m].
        retract_speed: Speed of the final retraction along the shaft [m/s].
    """

    scale: float = 1.0 / 3.0
    tremor_hz: float = 2.0
    max_speed: float = 0.01
    max_acceleration: float = 0.02
    max_jerk: float = 1.0
    min_depth: float = 0.005
    retract_speed: float = 0.03

    def __post_init__(self) -> None:
        """Reject values outside their ranges (naming the field and the range)."""
        for name, low, high in (
            ("scale", 1e-3, 10.0),
            ("tremor_hz", 0.1, 100.0),
            ("max_speed", 1e-4, 1.0),
            ("max_acceleration", 1e-4, 10.0),
            ("max_jerk", 1e-3, 1e3),
            ("min_depth", 0.0, 0.1),
            ("retract_speed", 1e-3, 0.5),
        ):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and low <= value <= high):
                raise TrocarError(f"teleop {name} must lie in [{low}, {high}], got {value}")


class TipCommander:
    """The tip target from the master's positions (see the module docstring).

    Args:
        X_WF: The port frame (4, 4) (z out of the body, origin at the trocar point).
        tip: Where the tip is when teleoperation starts (3,) [m] in W.
        max_insertion: Largest tip distance from the trocar point [m].
        options: Scaling, filter and limits.
        period: Control period [s].
    """

    def __init__(
        self,
        X_WF: npt.ArrayLike,
        tip: npt.ArrayLike,
        *,
        max_insertion: float,
        options: TeleopOptions | None = None,
        period: float = 1e-3,
    ) -> None:
        """Anchor the master at the origin and the target at ``tip``; the clutch is engaged."""
        self.options = options or TeleopOptions()
        self.X_WF = np.asarray(X_WF, dtype=np.float64).reshape(4, 4)
        self.max_insertion, self.period = float(max_insertion), float(period)
        self.position = self.limit(np.asarray(tip, dtype=np.float64).reshape(3))
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)
        self.raw = self.position.copy()
        self._stage = self.position.copy()
        self.smoothed = self.position.copy()
        self._smoothed_v = np.zeros(3)
        self._otg = Ruckig(3, self.period)
        self._input = InputParameter(3)
        self._output = OutputParameter(3)
        self._input.current_position = self.position.tolist()
        self._input.current_velocity = [0.0] * 3
        self._input.current_acceleration = [0.0] * 3
        self.master = np.zeros(3)
        self._anchor_master = self.master.copy()
        self._anchor_tip = self.raw.copy()
        self.engaged = True
        self.limited = False

    def limit(self, p_W: npt.ArrayLike) -> FloatArray:
        """``p_W`` moved to the nearest point inside the body limits (see the module docstring)."""
        R, f = self.X_WF[:3, :3], self.X_WF[:3, 3]
        p = R.T @ (np.asarray(p_W, dtype=np.float64) - f)
        p[2] = min(p[2], -self.options.min_depth)
        norm = float(np.linalg.norm(p))
        if norm > self.max_insertion:
            p *= self.max_insertion / norm
        return np.asarray(R @ p + f, dtype=np.float64)

    def move_master(self, p_M: npt.ArrayLike) -> None:
        """The master is at ``p_M`` (3,) [m]: with the clutch engaged the raw target follows."""
        p = np.asarray(p_M, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(p)):
            raise TrocarError(f"the master position must be 3 finite values [m], got {p}")
        self.master = p
        if self.engaged:
            wanted = self._anchor_tip + self.options.scale * (p - self._anchor_master)
            self.raw = self.limit(wanted)
            self.limited = bool(np.linalg.norm(self.raw - wanted) > 1e-12)

    def nudge(self, d_M: npt.ArrayLike) -> None:
        """Move the master by ``d_M`` (3,) [m] (a button press)."""
        self.move_master(self.master + np.asarray(d_M, dtype=np.float64).reshape(3))

    def set_clutch(self, engaged: bool) -> None:
        """Engage (the tip follows the master) or release the clutch; engaging re-anchors."""
        if engaged and not self.engaged:
            self._anchor_master = self.master.copy()
            self._anchor_tip = self.raw.copy()
        self.engaged = bool(engaged)

    def step(self) -> FloatArray:
        """Advance one period: the tremor filter, then the jerk-limited target; the target."""
        o = self.options
        w = 2.0 * np.pi * o.tremor_hz
        dt = self.period
        self._stage = self._stage + dt * w * (self.raw - self._stage)
        a = w * w * (self._stage - self.smoothed) - 2.0 * w * self._smoothed_v
        self._smoothed_v = self._smoothed_v + dt * a
        self.smoothed = self.smoothed + dt * self._smoothed_v
        inp = self._input
        inp.target_position = self.smoothed.tolist()
        inp.max_velocity = [o.max_speed] * 3
        inp.max_acceleration = [o.max_acceleration] * 3
        inp.max_jerk = [o.max_jerk] * 3
        result = self._otg.update(inp, self._output)
        if result not in (Result.Working, Result.Finished):
            raise TrocarError(f"the tip target's online trajectory failed ({result})")
        out = self._output
        self.position = np.array(out.new_position, dtype=np.float64)
        self.velocity = np.array(out.new_velocity, dtype=np.float64)
        self.acceleration = np.array(out.new_acceleration, dtype=np.float64)
        out.pass_to_input(inp)
        return self.position


__all__ = ["TeleopOptions", "TipCommander"]
