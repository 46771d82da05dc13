"""The safety monitor of a physics run: every tick, limits from the scenario's ``[safety]``.

:class:`SafetyMonitor` is a :class:`~trocar.sim.loop.Monitor` of every tick loop of the run. It
trips (stops the loop, and the run aborts and retracts, :mod:`trocar.task.retract`) on the first
of these, checked in this order:

- ``nan``: a non-finite value in the sensed state (joints, tip, shaft, tracker pose, forces) or
  in the last command (torques, joint reference);
- ``joint_margin_deg``: a joint closer than the margin to its limit;
- ``saturation_max_s``: the controller saturated the torques for longer than the limit;
- ``tracker_lost_max_s``: the instrument tracker has seen nothing for longer than the limit;
- in the port only (the last command's phase is an RCM phase and the tip lies at least
  ``port_depth_m`` past the wall plane): ``rcm_max`` (the shaft line's distance from the true
  trocar point, which moves with the patient), ``wall_force_max``, ``rim_force_max``, and
  ``path_max_m`` (the tip's distance from its planned point, the tube about the plan the tip may
  not leave).

The monitor judges the simulated truth (the trocar point where the patient is, the forces the
simulation applies), so a trip says what really happened to the patient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trocar.geometry import single
from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.rcm.metrics import rcm_error
from trocar.results.metrics import RCM_PHASES
from trocar.robots import iiwa14
from trocar.scenario.safety import SafetySpec
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD

#: The monitor's name in a tick loop's stop.
SAFETY = "safety"


@dataclass(frozen=True, slots=True)
class Trip:
    """What tripped the monitor.

    Attributes:
        monitor: The check (the ``[safety]`` key of its limit, or ``nan``).
        value: The measured value (in the limit's unit).
        limit: The limit.
        phase: The phase of the tick it tripped in.
        time_s: Simulated time of the trip [s].
        e_rcm_m: The RCM error at the trip [m] (NaN outside the port).
        wall_force_n: The wall force at the trip [N].
    """

    monitor: str
    value: float
    limit: float
    phase: str
    time_s: float
    e_rcm_m: float
    wall_force_n: float

    @property
    def reason(self) -> str:
        """One line: ``rcm_max: 0.00123 > 0.001``."""
        return f"{self.monitor}: {self.value:.4g} > {self.limit:.4g}"


def true_fulcrum(fulcrum: FloatArray, sample: WorldSample) -> FloatArray:
    """The true trocar point at a sample: the registered one moved with the patient (3,) [m]."""
    return np.asarray(fulcrum + sample.patient_offset)


def tip_depth(fulcrum: FloatArray, normal: FloatArray, sample: WorldSample) -> float:
    """How far the tip lies past the (moved) wall plane, into the body [m]."""
    return float((true_fulcrum(fulcrum, sample) - sample.tip) @ normal)


class SafetyMonitor:
    """Checks every tick against ``[safety]`` (see the module docstring); keeps the first trip.

    Args:
        spec: The limits.
        fulcrum: The true trocar point at rest (3,) [m] in W.
        normal: The port's outward normal ``z_F`` (3,) in W.
    """

    name = SAFETY

    def __init__(self, spec: SafetySpec, *, fulcrum: FloatArray, normal: FloatArray) -> None:
        """Keep the limits and zero the counters."""
        self.spec = spec
        self.fulcrum = np.asarray(fulcrum, dtype=np.float64)
        self.normal = np.asarray(normal, dtype=np.float64)
        self._margin = float(np.deg2rad(spec.joint_margin_deg))
        # The same values as floats, for the checks of every tick.
        self._fulcrum: list[float] = self.fulcrum.tolist()
        self._normal: list[float] = self.normal.tolist()
        self._q_min = np.array(iiwa14.Q_MIN, dtype=np.float64)
        self._q_max = np.array(iiwa14.Q_MAX, dtype=np.float64)
        self._saturated = 0
        self._lost = 0
        #: The first trip (None while none has happened) and the sample it tripped on.
        self.trip: Trip | None = None
        self.sample: WorldSample | None = None

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """The reason to stop at this tick, or None (see the module docstring)."""
        if self.trip is not None:
            return self.trip.reason
        found = self._first(sample, previous)
        if found is None:
            return None
        monitor, value, limit = found
        in_port = self._in_port(sample, previous)
        e = (
            float(rcm_error(true_fulcrum(self.fulcrum, sample), sample.tip, sample.axis))
            if in_port
            else float("nan")
        )
        self.trip = Trip(
            monitor=monitor,
            value=value,
            limit=limit,
            phase="" if previous is None else previous.phase,
            time_s=sample.t,
            e_rcm_m=e,
            wall_force_n=sample.wall_force,
        )
        self.sample = sample
        return self.trip.reason

    def _in_port(self, sample: WorldSample, previous: Command | None) -> bool:
        return (
            previous is not None
            and previous.phase in _RCM_PHASES
            and self._depth(_true_fulcrum(self._fulcrum, sample), sample.tip.tolist())
            > self.spec.port_depth_m
        )

    def _depth(self, fulcrum: list[float], tip: list[float]) -> float:
        """:func:`tip_depth` on floats."""
        n0, n1, n2 = self._normal
        return ((fulcrum[0] - tip[0]) * n0 + (fulcrum[1] - tip[1]) * n1) + (
            fulcrum[2] - tip[2]
        ) * n2

    def _first(
        self, sample: WorldSample, previous: Command | None
    ) -> tuple[str, float, float] | None:
        s = self.spec
        tau, q_ref = (_NONE, _NONE) if previous is None else (previous.tau, previous.q_ref)
        margin = _finite_margin(
            sample.q,
            sample.qd,
            sample.tip,
            sample.axis,
            sample.X_WI,
            sample.wall_force_vec,
            tau,
            q_ref,
            self._q_min,
            self._q_max,
        )
        if not (
            margin == margin  # NaN: a value was not finite
            and math.isfinite(sample.wall_force)
            and math.isfinite(sample.rim_force)
        ):
            return "nan", float("nan"), 0.0
        if margin < self._margin:
            # Reported as how far inside the margin the joint is [deg].
            return "joint_margin_deg", float(np.rad2deg(self._margin - margin)), 0.0
        self._saturated = self._saturated + 1 if previous is not None and previous.saturated else 0
        self._lost = 0 if sample.tracker_ok else self._lost + 1
        if self._saturated * CONTROL_PERIOD > s.saturation_max_s:
            return "saturation_max_s", self._saturated * CONTROL_PERIOD, s.saturation_max_s
        if self._lost * CONTROL_PERIOD > s.tracker_lost_max_s:
            return "tracker_lost_max_s", self._lost * CONTROL_PERIOD, s.tracker_lost_max_s
        if previous is None or previous.phase not in _RCM_PHASES:
            return None
        fulcrum = _true_fulcrum(self._fulcrum, sample)
        tip = sample.tip.tolist()
        if not self._depth(fulcrum, tip) > s.port_depth_m:
            return None
        e = single.rcm_error_of_floats(fulcrum, tip, sample.axis.tolist())
        if e > s.rcm_max:
            return "rcm_max", e, s.rcm_max
        if sample.wall_force > s.wall_force_max:
            return "wall_force_max", sample.wall_force, s.wall_force_max
        if sample.rim_force > s.rim_force_max:
            return "rim_force_max", sample.rim_force, s.rim_force_max
        r0, r1, r2 = previous.tip_ref.tolist()
        if math.isfinite(r0) and math.isfinite(r1) and math.isfinite(r2):
            d0, d1, d2 = tip[0] - r0, tip[1] - r1, tip[2] - r2
            off = single.norm3(d0, d1, d2)
            if off > s.path_max_m:
                return "path_max_m", off, s.path_max_m
        return None


#: The RCM phases, for a membership test every tick.
_RCM_PHASES = frozenset(RCM_PHASES)


@compiled
def _all_finite(v: FloatArray) -> bool:
    for i in range(v.shape[0]):  # noqa: SIM110 (a loop numba compiles)
        if not math.isfinite(v[i]):
            return False
    return True


#: The last command's arrays at the first tick (there is none).
_NONE = np.zeros(0)


@compiled
def _finite_margin(
    q: FloatArray,
    qd: FloatArray,
    tip: FloatArray,
    axis: FloatArray,
    X_WI: FloatArray,
    wall: FloatArray,
    tau: FloatArray,
    q_ref: FloatArray,
    q_min: FloatArray,
    q_max: FloatArray,
) -> float:
    """The joints' smallest distance to a limit [rad], or NaN if any value given is not finite.

    The values: the sensed joints and speeds, tip, shaft, tracker pose and wall force, and the
    last command's torques and joint reference; the margin ``min(q - q_min, q_max - q)``.
    """
    if not (
        _all_finite(q)
        and _all_finite(qd)
        and _all_finite(tip)
        and _all_finite(axis)
        and _all_finite(wall)
        and _all_finite(tau)
        and _all_finite(q_ref)
    ):
        return math.nan
    for i in range(X_WI.shape[0]):
        for j in range(X_WI.shape[1]):
            if not math.isfinite(X_WI[i, j]):
                return math.nan
    margin = math.inf
    for i in range(q.shape[0]):
        margin = min(margin, q[i] - q_min[i], q_max[i] - q[i])
    return margin


def _true_fulcrum(fulcrum: list[float], sample: WorldSample) -> list[float]:
    """:func:`true_fulcrum` on floats."""
    o0, o1, o2 = sample.patient_offset.tolist()
    return [fulcrum[0] + o0, fulcrum[1] + o1, fulcrum[2] + o2]


__all__ = ["SAFETY", "SafetyMonitor", "Trip", "tip_depth", "true_fulcrum"]
