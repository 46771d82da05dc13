"""``[faults.camera_dropout]`` in the vision pick: a span of simulated time without camera images.

The window starts ``time_s`` after the first tick of the phase its ``phase`` names (default
``"pick"``, the phase that uses the cameras) and lasts ``duration_s``. A window on ``home`` (the
task's first phase) counts from the run's start (simulated time 0); a window on a phase after the
pick touches no camera image and has no effect.

While the cameras are out the vision pick gets no new image: where it needs one (the scan, the
full-size pair of the pre-grasp view) it holds the arm still and waits, at most
:data:`CAMERA_WAIT_S` at a time, and gives up with ``camera_dropout`` when the dropout lasts
longer; the visual servo holds the arm still on each frame without an image and goes on when
images return, within its own time limit (else ``servo_not_converged``).
"""

from __future__ import annotations

from dataclasses import dataclass

from trocar.planning.trajectory import Trajectory, still
from trocar.scenario import Scenario
from trocar.sim.loop import TickLog
from trocar.task.context import PhysicsContext
from trocar.task.motion import follow

#: Longest the vision pick holds still waiting for a camera image, each time it needs one [s].
CAMERA_WAIT_S = 2.0
#: Phases of the task before the pick (their windows count from the run's start).
BEFORE_PICK = ("home",)


@dataclass(frozen=True)
class CameraOutage:
    """The cameras deliver no image for simulated times in ``[start_s, end_s)`` [s]."""

    start_s: float
    end_s: float

    def sees(self, t: float) -> bool:
        """Whether the cameras deliver an image at simulated time ``t`` [s]."""
        return not (self.start_s <= t < self.end_s)


def camera_outage(scenario: Scenario, pick_start_s: float) -> CameraOutage | None:
    """The scenario's camera dropout for a pick that starts at ``pick_start_s`` [s], if any.

    None when there is no ``[faults.camera_dropout]`` or its phase comes after the pick.
    """
    spec = scenario.faults.camera_dropout
    if spec is None:
        return None
    if spec.phase == "pick":
        t0 = pick_start_s
    elif spec.phase in BEFORE_PICK:
        t0 = 0.0
    else:
        return None
    return CameraOutage(t0 + spec.time_s, t0 + spec.time_s + spec.duration_s)


@dataclass(frozen=True)
class Waited:
    """A wait for a camera image: its ticks, whether an image came and the time waited [s]."""

    log: TickLog | None
    seeing: bool
    waited_s: float


def await_image(ctx: PhysicsContext, phase: str, outage: CameraOutage | None) -> Waited:
    """Hold the arm still until the cameras see again, at most :data:`CAMERA_WAIT_S`."""
    data = ctx.world.data
    assert data is not None
    t = float(data.time)
    if outage is None or outage.sees(t):
        return Waited(None, True, 0.0)
    wait = min(outage.end_s - t, CAMERA_WAIT_S)
    result = follow(ctx, Trajectory([still(phase, ctx.world.q, wait)]), payload=False)
    now = float(data.time)
    return Waited(result.log, outage.sees(now) and result.stop is None, now - t)


__all__ = ["CAMERA_WAIT_S", "CameraOutage", "Waited", "await_image", "camera_outage"]
