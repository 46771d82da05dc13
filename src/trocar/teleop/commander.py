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

    u' = w (r - u),    a = w^2 (u - p) - 2 w v,    w = 2 pi tremor_hz

integrated every control period with the speed ``|v|`` held to ``max_speed``. Physiological
tremor (8-12 Hz) is attenuated by about ``(f / tremor_hz)^3``: 64-216x at the default 2 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray


@dataclass(frozen=True)
class TeleopOptions:
    """Settings of the teleoperation.

    Attributes:
        scale: Tip displacement per master displacement (1/3: motion scaling 1:3).
        tremor_hz: Cutoff of the tremor filter [Hz].
        max_speed: Largest tip-target speed [m/s].
        min_depth: Margin of the tip below the port plane [m].
        retract_speed: Speed of the final retraction along the shaft [m/s].
    """

    scale: float = 1.0 / 3.0
    tremor_hz: float = 2.0
    max_speed: float = 0.05
    min_depth: float = 0.005
    retract_speed: float = 0.03

    def __post_init__(self) -> None:
        """Reject values outside their ranges (naming the field and the range)."""
        for name, low, high in (
            ("scale", 1e-3, 10.0),
            ("tremor_hz", 0.1, 100.0),
            ("max_speed", 1e-4, 1.0),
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
        """Advance the tremor filter one period toward the raw target; the filtered target."""
        w = 2.0 * np.pi * self.options.tremor_hz
        dt = self.period
        self._stage = self._stage + dt * w * (self.raw - self._stage)
        a = w * w * (self._stage - self.position) - 2.0 * w * self.velocity
        v = self.velocity + dt * a
        speed = float(np.linalg.norm(v))
        if speed > self.options.max_speed:
            v *= self.options.max_speed / speed
        self.acceleration = (v - self.velocity) / dt
        self.velocity = v
        self.position = self.position + dt * v
        return self.position


__all__ = ["TeleopOptions", "TipCommander"]
