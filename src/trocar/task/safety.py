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
            and previous.phase in RCM_PHASES
            and tip_depth(self.fulcrum, self.normal, sample) > self.spec.port_depth_m
        )

    def _first(
        self, sample: WorldSample, previous: Command | None
    ) -> tuple[str, float, float] | None:
        s = self.spec
        if not _finite(sample, previous):
            return "nan", float("nan"), 0.0
        q = sample.q
        margin = float(np.minimum(q - iiwa14.Q_MIN, iiwa14.Q_MAX - q).min())
        if margin < self._margin:
            # Reported as how far inside the margin the joint is [deg].
            return "joint_margin_deg", float(np.rad2deg(self._margin - margin)), 0.0
        self._saturated = self._saturated + 1 if previous is not None and previous.saturated else 0
        self._lost = 0 if sample.tracker_ok else self._lost + 1
        if self._saturated * CONTROL_PERIOD > s.saturation_max_s:
            return "saturation_max_s", self._saturated * CONTROL_PERIOD, s.saturation_max_s
        if self._lost * CONTROL_PERIOD > s.tracker_lost_max_s:
            return "tracker_lost_max_s", self._lost * CONTROL_PERIOD, s.tracker_lost_max_s
        if previous is None or not self._in_port(sample, previous):
            return None
        e = single.rcm_error(true_fulcrum(self.fulcrum, sample), sample.tip, sample.axis)
        if e > s.rcm_max:
            return "rcm_max", e, s.rcm_max
        if sample.wall_force > s.wall_force_max:
            return "wall_force_max", sample.wall_force, s.wall_force_max
        if sample.rim_force > s.rim_force_max:
            return "rim_force_max", sample.rim_force, s.rim_force_max
        if np.isfinite(previous.tip_ref).all():
            off = single.norm(sample.tip - previous.tip_ref)
            if off > s.path_max_m:
                return "path_max_m", off, s.path_max_m
        return None


def _finite(sample: WorldSample, previous: Command | None) -> bool:
    values = [sample.q, sample.qd, sample.tip, sample.axis, sample.X_WI, sample.wall_force_vec]
    if previous is not None:
        values += [previous.tau, previous.q_ref]
    flat = np.concatenate([v.ravel() for v in values])
    # A sum is finite only if every term is (a finite sum that overflows is checked term by
    # term): one reduction instead of a check per array, every tick.
    if math.isfinite(float(flat.sum()) + sample.wall_force + sample.rim_force):
        return True
    return bool(
        np.isfinite(flat).all()
        and math.isfinite(sample.wall_force)
        and math.isfinite(sample.rim_force)
    )


__all__ = ["SAFETY", "SafetyMonitor", "Trip", "tip_depth", "true_fulcrum"]
