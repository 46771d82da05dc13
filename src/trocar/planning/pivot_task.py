"""Plan the whole RCM task: approach, insertion, pivot, still, pivot_reverse, still, retraction.

The pivot is solved first with a free arm angle (it is the demanding part); its global
configuration and start arm angle then fix the end of the insertion, so the arm passes from one
phase to the next without a jump:

- **insertion**: the tip moves along the port axis from ``approach_height`` above the port to the
  depth of the path's start (``-p_z(0)``), shaft along ``-z_F``; when the path starts off the axis,
  a straight lead-in line from that axis point to ``p(0)`` follows (both RCM-exact);
- **approach**: a straight joint-space move from the start pose to the first insertion pose;
- **pivot_reverse** and **retraction** are the pivot and the insertion played backwards (the same
  joint paths, so they cannot fail once the forward phases succeeded);
- **still**: dwells at the pivot's end and start.

If the pivot cannot be solved, the insertion is solved on its own so that the run can still
execute and log approach and insertion before it stops with the pivot's reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.planning.timing import fit_time_law
from trocar.planning.trajectory import Segment, Trajectory, joint_move, still
from trocar.rcm.motion import ToolMotion
from trocar.rcm.paths import Line, RollProfile
from trocar.rcm.pivot import JointPath, PivotOptions, PivotSolution, PortSetup, solve_motion

#: The phases of the port task, in order.
PHASES = ("approach", "insertion", "pivot", "still", "pivot_reverse", "still", "retraction")
#: The phases of the whole task, in order (the port task between the free-space phases).
TASK_PHASES = ("home", "pick", "transport", *PHASES, "place", "home")
PhaseStatus = Literal["success", "failed", "skipped"]

# Lead-in lines shorter than this [m] are skipped (the path starts on the port axis).
_ON_AXIS_M = 1e-9


@dataclass(frozen=True, slots=True)
class TaskLimits:
    """Speed and timing limits of a task (SI units).

    Attributes:
        tip_speed: Tip speed limit while pivoting [m/s].
        tip_acceleration: Tip acceleration limit [m/s^2].
        insertion_speed: Tip speed limit along the port axis [m/s].
        joint_speed: Joint speed limits [rad/s] (7,).
        joint_acceleration: Joint acceleration limits [rad/s^2] (7,).
        approach_height: Tip height above the port at the end of the approach [m].
        dwell: Duration of each still phase [s].
    """

    tip_speed: float
    tip_acceleration: float
    insertion_speed: float
    joint_speed: FloatArray
    joint_acceleration: FloatArray
    approach_height: float
    dwell: float


@dataclass(frozen=True, slots=True)
class PhasePlan:
    """Planning outcome of one phase.

    Attributes:
        name: Phase name (one of :data:`PHASES`).
        status: ``"success"``, ``"failed"`` or ``"skipped"`` (not reached).
        planning_time_s: Wall time spent planning it [s].
        reason: Why it failed (empty otherwise).
    """

    name: str
    status: PhaseStatus
    planning_time_s: float = 0.0
    reason: str = ""


@dataclass(frozen=True)
class TaskPlan:
    """The planned task, complete or up to the phase that failed.

    Attributes:
        success: Whether every phase was planned.
        phases: Planning outcome per phase, in execution order.
        trajectory: The executable trajectory (the phases before a failure when it failed).
        pivot: The pivot solution (with the objective and the RCM check of the interpolant).
        failure_phase: Name of the failed phase (None on success).
        reason: Why it failed (empty on success).
    """

    success: bool
    phases: list[PhasePlan]
    trajectory: Trajectory
    pivot: PivotSolution | None
    failure_phase: str | None = None
    reason: str = ""
    joint_paths: dict[str, JointPath] = field(default_factory=dict)


def _cartesian_segment(
    phase: str, path: JointPath, motion: ToolMotion, limits: TaskLimits, speed: float
) -> Segment:
    """Time a solved Cartesian motion under the tip and joint limits."""
    spline = path.interpolant()
    sigma = np.linspace(0.0, path.length, max(200, 4 * path.s.size))
    law = fit_time_law(
        path.length,
        spline(sigma, 1),
        spline(sigma, 2),
        progress_speed=speed,
        progress_acceleration=limits.tip_acceleration,
        joint_speed=limits.joint_speed,
        joint_acceleration=limits.joint_acceleration,
    )
    return Segment(
        phase=phase,
        kind="cartesian",
        law=law,
        q_start=path.q[0],
        q_end=path.q[-1],
        path=path,
        motion=motion,
    )


def _lead_in(pivot: ToolMotion) -> ToolMotion | None:
    """Straight line from the port axis at the start depth to the path's start, if needed.

    It keeps the pivot's start roll: the roll profile belongs to the pivot, and the lead-in must
    end in the pose the pivot starts from.
    """
    p0 = pivot.tip(0.0)
    on_axis = np.array([0.0, 0.0, p0[2]])
    if np.linalg.norm(p0 - on_axis) < _ON_AXIS_M:
        return None
    roll = RollProfile.constant(float(pivot.roll.roll(0.0)))
    return ToolMotion(Line(on_axis, p0), roll=roll, name="lead_in")


def phase_segments(plan: TaskPlan) -> list[tuple[PhasePlan, int, int]]:
    """Each planned phase with the range ``[first, end)`` of the segments it owns.

    Phases are laid out in order and each owns consecutive segments of its name; a ``still``
    owns one (two stills follow each other only across a pivot_reverse). A phase that was not
    planned owns an empty range.
    """
    segments = plan.trajectory.segments
    out: list[tuple[PhasePlan, int, int]] = []
    k = 0
    for phase in plan.phases:
        first = k
        while k < len(segments) and segments[k].phase == phase.name:
            k += 1
            if phase.name == "still":
                break
        out.append((phase, first, k))
    return out


def plan_pivot_task(
    setup: PortSetup,
    pivot: ToolMotion,
    q_start: FloatArray,
    limits: TaskLimits,
    options: PivotOptions | None = None,
    *,
    keep_sides: bool = False,
) -> TaskPlan:
    """Plan every phase of the task (see the module docstring).

    Args:
        setup: Port, base and instrument-in-hand poses.
        pivot: The pivot motion (tip path inside the body and roll profile).
        q_start: Start pose of the arm [rad] (7,).
        limits: Speed and timing limits.
        options: Pivot solver settings.
        keep_sides: Plan only configurations on the side of the elbow (the sign of q4) that
            ``q_start`` is on, so that the approach from it does not pass the stretched elbow
            q4 = 0 (where the manipulability is 0); default any configuration.

    Returns:
        A :class:`TaskPlan`; on failure its trajectory holds the phases that precede the failure.
    """
    opts = options or PivotOptions()
    depth0 = -float(pivot.tip(0.0)[2])
    lead_in = _lead_in(pivot)
    insertion = ToolMotion.axial_line(
        -limits.approach_height, depth0, roll=float(pivot.roll.roll(0.0)), name="insertion"
    )

    sides = None
    if keep_sides:
        sides = np.array([0.0, 1.0 if float(np.asarray(q_start)[3]) >= 0.0 else -1.0, 0.0])
    pivot_solution = solve_motion(pivot, setup, opts, gc=sides)
    gc = pivot_solution.path.gc if pivot_solution.path is not None else None
    psi_join = float(pivot_solution.path.psi[0]) if pivot_solution.path is not None else None

    lead_solution: PivotSolution | None = None
    if lead_in is not None and pivot_solution.success:
        lead_solution = solve_motion(lead_in, setup, opts, psi_end=psi_join, gc=gc)
        psi_join = float(lead_solution.path.psi[0]) if lead_solution.path is not None else None
        if not lead_solution.success:
            gc = None
    insertion_solution = solve_motion(insertion, setup, opts, psi_end=psi_join, gc=gc)

    times = {
        "insertion": insertion_solution.planning_time_s
        + (lead_solution.planning_time_s if lead_solution else 0.0),
        "pivot": pivot_solution.planning_time_s,
    }
    segments: list[Segment] = []
    paths: dict[str, JointPath] = {}
    phases: list[PhasePlan] = []

    def fail(name: str, reason: str) -> TaskPlan:
        phases.append(PhasePlan(name, "failed", times.get(name, 0.0), reason))
        phases.extend(PhasePlan(n, "skipped") for n in PHASES[len(phases) :])
        return TaskPlan(
            success=False,
            phases=phases,
            trajectory=Trajectory(segments),
            pivot=pivot_solution,
            failure_phase=name,
            reason=reason,
            joint_paths=paths,
        )

    if insertion_solution.path is None:
        return fail(
            "approach",
            f"approach: the insertion start is unreachable ({insertion_solution.reason})",
        )
    joint_speed, joint_accel = limits.joint_speed, limits.joint_acceleration
    t0 = time.perf_counter()
    segments.append(
        joint_move(
            "approach",
            np.asarray(q_start, dtype=np.float64),
            insertion_solution.path.q[0],
            joint_speed=joint_speed,
            joint_acceleration=joint_accel,
        )
    )
    phases.append(PhasePlan("approach", "success", time.perf_counter() - t0))

    t0 = time.perf_counter()
    inserted = [(insertion_solution.path, insertion, limits.insertion_speed)]
    if lead_in is not None and lead_solution is not None:
        if lead_solution.path is None:
            return fail("insertion", lead_solution.reason)
        inserted.append((lead_solution.path, lead_in, limits.tip_speed))
    for path, motion, speed in inserted:
        segments.append(_cartesian_segment("insertion", path, motion, limits, speed))
    times["insertion"] += time.perf_counter() - t0
    phases.append(PhasePlan("insertion", "success", times["insertion"]))
    paths["insertion"] = insertion_solution.path

    if pivot_solution.path is None:
        return fail("pivot", pivot_solution.reason)
    t0 = time.perf_counter()
    forward = _cartesian_segment("pivot", pivot_solution.path, pivot, limits, limits.tip_speed)
    times["pivot"] += time.perf_counter() - t0
    paths["pivot"] = pivot_solution.path
    segments.append(forward)
    phases.append(PhasePlan("pivot", "success", times["pivot"]))

    q_end = pivot_solution.path.q[-1]
    segments.append(still("still", q_end, limits.dwell))
    phases.append(PhasePlan("still", "success"))

    t0 = time.perf_counter()
    backward = _cartesian_segment(
        "pivot_reverse", pivot_solution.path.reversed(), pivot.reversed(), limits, limits.tip_speed
    )
    segments.append(backward)
    phases.append(PhasePlan("pivot_reverse", "success", time.perf_counter() - t0))
    segments.append(still("still", pivot_solution.path.q[0], limits.dwell))
    phases.append(PhasePlan("still", "success"))

    t0 = time.perf_counter()
    for path, motion, speed in reversed(inserted):
        segments.append(
            _cartesian_segment("retraction", path.reversed(), motion.reversed(), limits, speed)
        )
    phases.append(PhasePlan("retraction", "success", time.perf_counter() - t0))
    return TaskPlan(
        success=True,
        phases=phases,
        trajectory=Trajectory(segments),
        pivot=pivot_solution,
        joint_paths=paths,
    )
