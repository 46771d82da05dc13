"""Seeded fault injection in the physics world: tracker faults, patient motion and disturbances.

A :class:`FaultInjector` attached to a :class:`~trocar.sim.world.World`
(:meth:`~trocar.sim.world.World.attach_faults`) acts through three hooks of the world:

- before every sense (:meth:`FaultInjector.before_sense`): the patient moves (a fulcrum shift
  ramped in with a smoothstep ``s^2 (3 - 2 s)`` over its ramp, plus breathing
  ``A sin(2 pi f t) d``): the attached wall's trocar point and the phantom body (its shell and
  port rims) are put at their rest place plus the patient offset; an impulse pushes the instrument
  at its centre of mass (``xfrc_applied``) while it lasts;
- on the tracker's pose (:meth:`FaultInjector.track`): the tracker measures at ``rate_hz`` (a
  sample every ``1 / rate_hz`` of simulated time) with Gaussian noise (position per component,
  rotation as a left-multiplied ``exp([w]x)``, ``w ~ N(0, s^2 I)``), delivers each measurement
  ``latency_s`` later, and during a dropout delivers nothing (the last pose is held and the
  sample says the tracker is lost);
- on the arm torques (:meth:`FaultInjector.torque`): Gaussian noise per joint, every tick.

A fault with a start time counts it from the first tick of a named phase: the injector is also a
:class:`~trocar.sim.loop.Monitor` of the tick loop (it never stops it) that notes the simulated
time at which each phase label first appears in the commands.

Determinism: the tracker and the torque noise draw from two generators spawned from one seed, so
the same seed and faults give the same draws, and switching one fault on does not change the
other's draws.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.geometry.se3 import perturb_pose

if TYPE_CHECKING:
    from trocar.sim.loop import Command
    from trocar.sim.sample import WorldSample
    from trocar.sim.world import World

#: Control period the phase clock assumes between a command and the next sample [s].
_PERIOD = 1e-3


@dataclass(frozen=True, slots=True)
class Window:
    """The span ``[t0 + time_s, t0 + time_s + duration_s)`` [s], t0 the first tick of ``phase``."""

    phase: str
    time_s: float
    duration_s: float


@dataclass(frozen=True, slots=True)
class TrackerModel:
    """The optical tracker: noise std (position [m], rotation [rad]), rate [Hz], latency [s]."""

    position_std: float = 0.0
    rotation_std: float = 0.0
    rate_hz: float = 1000.0
    latency_s: float = 0.0


class FaultInjector:
    """The faults of one run (all optional; see the module docstring).

    Args:
        seed: Seed of the noise generators.
        tracker: The tracker's noise, rate and latency (None: a perfect 1 kHz tracker).
        dropout: When the tracker sees nothing.
        shift: When the patient moves by ``shift_offset`` (its ``duration_s`` is the ramp).
        shift_offset: The patient's displacement (3,) [m] in W.
        breathing: ``(amplitude [m], frequency [Hz], unit direction (3,))`` or None.
        impulse: When the instrument is pushed with ``impulse_force``.
        impulse_force: The push (3,) [N] in W.
        torque_std: Standard deviation of the joint-torque noise [N m].
    """

    name = "faults"

    def __init__(
        self,
        *,
        seed: int,
        tracker: TrackerModel | None = None,
        dropout: Window | None = None,
        shift: Window | None = None,
        shift_offset: FloatArray | None = None,
        breathing: tuple[float, float, FloatArray] | None = None,
        impulse: Window | None = None,
        impulse_force: FloatArray | None = None,
        torque_std: float = 0.0,
    ) -> None:
        """Keep the faults and spawn the generators."""
        tracker_seed, torque_seed = np.random.SeedSequence(seed).spawn(2)
        self._tracker_rng = np.random.default_rng(tracker_seed)
        self._torque_rng = np.random.default_rng(torque_seed)
        self.tracker = tracker
        self.dropout = dropout
        self.shift = shift
        self.shift_offset = np.zeros(3) if shift_offset is None else np.asarray(shift_offset)
        self.breathing = breathing
        self.impulse = impulse
        self.impulse_force = np.zeros(3) if impulse_force is None else np.asarray(impulse_force)
        self.torque_std = float(torque_std)
        #: Simulated time of the first tick of each phase seen so far [s].
        self.phase_starts: dict[str, float] = {}
        self._queue: deque[tuple[float, FloatArray]] = deque()
        self._next_sample = 0.0
        self._delivered: FloatArray | None = None
        self._stamp = 0.0
        self._rest: dict[str, FloatArray] = {}
        self._wall_id: int | None = None

    # -- the phase clock (a monitor that never stops the loop) --------------------------------

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """Note the start of the previous tick's phase if it is new; never stop."""
        if previous is not None and previous.phase not in self.phase_starts:
            self.phase_starts[previous.phase] = sample.t - _PERIOD
        return None

    def in_window(self, window: Window | None, t: float) -> bool:
        """Whether ``t`` [s] lies in ``window`` (False before its phase has started)."""
        if window is None or window.phase not in self.phase_starts:
            return False
        start = self.phase_starts[window.phase] + window.time_s
        return start <= t < start + window.duration_s

    def patient_offset(self, t: float) -> FloatArray:
        """Displacement of the patient at time ``t`` (3,) [m] in W."""
        offset = np.zeros(3)
        shift = self.shift
        if shift is not None and shift.phase in self.phase_starts:
            s = (t - self.phase_starts[shift.phase] - shift.time_s) / shift.duration_s
            s = min(max(s, 0.0), 1.0)
            offset += self.shift_offset * (s * s * (3.0 - 2.0 * s))
        if self.breathing is not None:
            amplitude, frequency, direction = self.breathing
            offset += amplitude * np.sin(2.0 * np.pi * frequency * t) * direction
        return offset

    # -- world hooks --------------------------------------------------------------------------

    def before_sense(self, world: World) -> FloatArray:
        """Move the patient and apply an impulse for the current time; the offset (3,) [m]."""
        model, data = world.model, world.data
        assert data is not None
        t = float(data.time)
        offset = self.patient_offset(t)
        phantom = int(model.body("phantom").id)
        if "phantom" not in self._rest:
            self._rest["phantom"] = np.array(model.body_pos[phantom])
        wall = world.wall
        if wall is not None and id(wall) != self._wall_id:
            self._wall_id = id(wall)
            self._rest["wall"] = np.array(wall.O_F)
        if np.any(offset) or "moved" in self._rest:
            self._rest["moved"] = np.zeros(0)
            model.body_pos[phantom] = self._rest["phantom"] + offset
            if wall is not None:
                wall.O_F = self._rest["wall"] + offset
        if self.impulse is not None:
            body = world.scene.instrument_name
            force = self.impulse_force if self.in_window(self.impulse, t) else np.zeros(3)
            data.xfrc_applied[model.body(body).id, :3] = force
        return offset

    def track(self, t: float, X_true: FloatArray) -> tuple[FloatArray, bool, float]:
        """The tracker's pose at ``t`` [s] of the true ``X_true``, whether it sees, its age [s].

        The age is how long before ``t`` the delivered pose was measured (its time stamp).
        """
        tracker = self.tracker or TrackerModel()
        if t + 1e-9 >= self._next_sample:
            self._queue.append((t, self._noisy(X_true, tracker)))
            self._next_sample = max(self._next_sample + 1.0 / tracker.rate_hz, t)
        due = t - tracker.latency_s + 1e-9
        while self._queue and self._queue[0][0] <= due:
            stamp, pose = self._queue.popleft()
            if not self.in_window(self.dropout, t):
                self._delivered, self._stamp = pose, stamp
        lost = self.in_window(self.dropout, t)
        if self._delivered is None:
            self._delivered, self._stamp = X_true.copy(), t
        return self._delivered.copy(), not lost, t - self._stamp

    def _noisy(self, X: FloatArray, tracker: TrackerModel) -> FloatArray:
        return perturb_pose(X.copy(), self._tracker_rng, tracker.position_std, tracker.rotation_std)

    def torque(self, tau: FloatArray) -> FloatArray:
        """``tau`` with the joint-torque noise added (7,) [N m]."""
        if self.torque_std <= 0.0:
            return tau
        return tau + self._torque_rng.normal(0.0, self.torque_std, tau.shape)

    def release(self, world: World) -> None:
        """Put the phantom back at rest and remove the impulse."""
        if world.data is None:
            return
        if "phantom" in self._rest:
            world.model.body_pos[world.model.body("phantom").id] = self._rest["phantom"]
        world.data.xfrc_applied[:] = 0.0
        mujoco.mj_kinematics(world.model, world.data)


__all__ = ["FaultInjector", "TrackerModel", "Window"]
