"""Time-parameterised joint trajectories made of rest-to-rest segments.

Each :class:`Segment` joins a path interpolant ``Q(sigma)`` with a :class:`TimeLaw`
``sigma(t)``, or holds a timed free-space path (:func:`free_move`, a
:class:`~trocar.planning.freespace.TimedPath` that carries its own timing); a :class:`Trajectory`
is the sequence of segments of a task, each tagged with its phase (approach, insertion, pivot,
still, pivot_reverse, retraction). Sampling gives q, qdot and qddot from the same interpolant the
planner checked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicHermiteSpline

from trocar.geometry.arrays import FloatArray
from trocar.planning.timing import TimeLaw
from trocar.rcm.motion import ToolMotion
from trocar.rcm.pivot import JointPath

SegmentKind = Literal["joint", "cartesian", "still", "free"]


class TimedJointPath(Protocol):
    """A joint trajectory with its own timing (e.g. a planned free-space path)."""

    @property
    def duration(self) -> float:
        """Duration [s]."""
        ...

    def sample(self, t: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q, qdot, qddot)`` at times t [s] from its start, each (n, 7)."""
        ...


@dataclass(frozen=True)
class Segment:
    """One rest-to-rest piece of a trajectory.

    Attributes:
        phase: Phase name the segment belongs to.
        kind: ``"joint"`` (straight line in joint space), ``"cartesian"`` (an RCM motion solved
            into a :class:`~trocar.rcm.pivot.JointPath`), ``"still"`` (a dwell) or ``"free"``
            (a timed free-space path, :attr:`timed`).
        law: The time law of the progress sigma (unused by a free segment).
        q_start: Joint positions at the start [rad] (7,).
        q_end: Joint positions at the end [rad] (7,).
        path: The joint path of a Cartesian segment (None otherwise).
        motion: The tool motion a Cartesian segment realises (None otherwise).
        planning_time_s: Wall time spent planning this segment [s].
        dwell_s: Duration of a still segment [s].
        timed: The timed path of a free segment (None otherwise); it is sampled as it is.
    """

    phase: str
    kind: SegmentKind
    law: TimeLaw
    q_start: FloatArray
    q_end: FloatArray
    path: JointPath | None = None
    motion: ToolMotion | None = None
    planning_time_s: float = 0.0
    dwell_s: float = 0.0
    timed: TimedJointPath | None = None
    _spline: CubicHermiteSpline | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Build the interpolant once."""
        if self.path is not None and self._spline is None:
            object.__setattr__(self, "_spline", self.path.interpolant())

    @property
    def duration(self) -> float:
        """Duration [s]."""
        if self.timed is not None:
            return float(self.timed.duration)
        return self.dwell_s if self.kind == "still" else self.law.duration

    def sample(self, t: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(q, qdot, qddot)`` at local times t [s] from the segment's start, each (n, 7)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if self.timed is not None:
            return self.timed.sample(t)
        if self.kind == "still":
            q = np.broadcast_to(self.q_end, (t.size, 7)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        sigma, rate, accel = self.law.evaluate(t)
        if self._spline is not None:
            Q = self._spline(sigma)
            d1 = self._spline(sigma, 1)
            d2 = self._spline(sigma, 2)
        else:
            delta = self.q_end - self.q_start
            Q = self.q_start + sigma[:, None] * delta
            d1 = np.broadcast_to(delta, Q.shape)
            d2 = np.zeros_like(Q)
        return Q, d1 * rate[:, None], d2 * rate[:, None] ** 2 + d1 * accel[:, None]

    def planned_tip_F(self, t: npt.ArrayLike) -> FloatArray | None:
        """Planned tip positions in {F} [m] at local times t (None unless Cartesian)."""
        if self.motion is None:
            return None
        sigma, _, _ = self.law.evaluate(np.atleast_1d(np.asarray(t, dtype=np.float64)))
        length = self.motion.path.length
        s = self.motion.path.s_at_arc_length(np.clip(sigma, 0.0, length))
        return self.motion.tip(np.clip(s, 0.0, 1.0))


def joint_move(
    phase: str,
    q_start: FloatArray,
    q_end: FloatArray,
    *,
    joint_speed: FloatArray,
    joint_acceleration: FloatArray,
) -> Segment:
    """A straight joint-space move, synchronised so every joint starts and stops together.

    Progress sigma runs from 0 to 1 with ``q = q_start + sigma (q_end - q_start)``; the cruise
    rate and the ramp follow from the joint with the tightest limit.
    """
    delta = np.abs(np.asarray(q_end) - np.asarray(q_start))
    if delta.max() < 1e-15:
        law = TimeLaw(length=0.0, speed=1.0, ramp_time=0.0)
    else:
        with np.errstate(divide="ignore"):
            rate = float(np.min(np.where(delta > 0, joint_speed / delta, np.inf)))
            accel = float(np.min(np.where(delta > 0, joint_acceleration / delta, np.inf)))
        law = TimeLaw.fit(1.0, rate, accel)
    return Segment(phase=phase, kind="joint", law=law, q_start=q_start, q_end=q_end)


def free_move(phase: str, timed: TimedJointPath, *, planning_time_s: float = 0.0) -> Segment:
    """A segment that follows a timed free-space path (e.g. ``plan_free(...).trajectory``).

    Its q, qdot and qddot are the timed path's own samples (the spline the planner re-checked);
    ``q_start`` and ``q_end`` are its values at 0 and at its duration.
    """
    ends = timed.sample(np.array([0.0, timed.duration]))[0]
    return Segment(
        phase=phase,
        kind="free",
        law=TimeLaw(length=0.0, speed=1.0, ramp_time=0.0),
        q_start=ends[0].copy(),
        q_end=ends[1].copy(),
        planning_time_s=planning_time_s,
        timed=timed,
    )


def still(phase: str, q: FloatArray, duration: float) -> Segment:
    """A dwell at q for ``duration`` [s]."""
    return Segment(
        phase=phase,
        kind="still",
        law=TimeLaw(length=0.0, speed=1.0, ramp_time=0.0),
        q_start=q,
        q_end=q,
        dwell_s=duration,
    )


@dataclass(frozen=True)
class SampledTrajectory:
    """A trajectory sampled at a fixed period.

    Attributes:
        t: Times [s] (n,).
        segment: Index of the segment of each sample (n,).
        phase: Phase name of each sample (n,).
        q: Joint positions [rad] (n, 7).
        qd: Joint velocities [rad/s] (n, 7).
        qdd: Joint accelerations [rad/s^2] (n, 7).
    """

    t: FloatArray
    segment: npt.NDArray[np.int64]
    phase: npt.NDArray[np.str_]
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray


@dataclass(frozen=True)
class Trajectory:
    """A sequence of segments, back to back."""

    segments: Sequence[Segment]

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(sum(s.duration for s in self.segments))

    @property
    def start_times(self) -> FloatArray:
        """Start time of every segment [s]."""
        durations = np.array([s.duration for s in self.segments])
        return np.concatenate([[0.0], np.cumsum(durations)[:-1]])

    def sample(self, period: float = 1e-3) -> SampledTrajectory:
        """Sample every segment at ``period`` [s], the last sample at the very end.

        Samples at a boundary belong to the later segment; the final sample belongs to the last.
        """
        total = self.duration
        n = int(np.floor(total / period + 1e-9)) + 1
        t = np.arange(n, dtype=np.float64) * period
        if t[-1] < total - 1e-12:
            t = np.append(t, total)
        starts = self.start_times
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)
        q = np.empty((t.size, 7))
        qd = np.empty_like(q)
        qdd = np.empty_like(q)
        for k, segment in enumerate(self.segments):
            mask = index == k
            if mask.any():
                q[mask], qd[mask], qdd[mask] = segment.sample(t[mask] - starts[k])
        phases = np.array([s.phase for s in self.segments])[index]
        return SampledTrajectory(t=t, segment=index, phase=phases, q=q, qd=qd, qdd=qdd)
