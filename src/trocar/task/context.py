"""What the phases of a physics run share: the options and one typed, explicit state.

The phases of :mod:`trocar.task.phases` read and set the fields of one :class:`PhysicsContext`
(the world they act on, the grasp they made, the tool-in-hand transform they measured, the plan
they follow); every field has one writer, named in its description. Results for the summary go
into each phase's :class:`~trocar.task.record.PhaseOutcome`, not here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.planning.freespace import FreeSpaceOptions
from trocar.planning.pivot_task import TaskPlan
from trocar.rcm.pivot import PortSetup
from trocar.scenario import Scenario
from trocar.sim.grasp import GraspResult
from trocar.sim.loop import Monitor
from trocar.sim.world import World

#: The instrument the task picks.
INSTRUMENT = "instrument_1"


@dataclass(frozen=True, slots=True)
class PhysicsOptions:
    """Options of a physics run.

    Attributes:
        rcm_loop: Whether the adaptive RCM loop corrects the reference (False: it only logs).
            Off, the joint plan made with the tool measured above the port is tracked as it is:
            on rp3b the shaft then passes up to 0.25 mm from the trocar point while pivoting
            (the arm's tracking error and the instrument's give in the hand), against 0.32 um
            with the loop.
        grasp_pose_error: Added to the ground-truth instrument position the grasp is planned
            from (3,) [m] in W (a stand-in for a perception error; tests use it to miss). The
            ground-truth pick only (``perception = "ground-truth"``), as ``grasp_jitter_m``.
        grasp_jitter_m: Standard deviation [m] of a seeded horizontal offset (x, y in W, drawn
            from ``numpy.random.default_rng(scenario.seed)``) added to that position as well, so
            that runs with different seeds grasp the handle a few mm apart and differ
            (``trocar bench sim``); 0 (the default): no offset, and the run does not depend on
            the seed (no tracker noise by default).
        monitors: Watch every tick of every phase and may stop the run there (the phase is then
            ``aborted``); see :class:`~trocar.sim.loop.Monitor`.
        perception: How the pick finds the instrument: ``"vision"`` (the hand's stereo cameras,
            IBVS and the stereo pose; :class:`~trocar.task.phases.VisionPick`) or
            ``"ground-truth"`` (the tracker's pose; :class:`~trocar.task.phases.Pick`).
        free_space: Settings of the free-space moves (planner, budget, clearance,
            manipulability floor, retries, ...); each move sets its own seed (the scenario's
            plus an offset per phase), joint speed and acceleration limits and lever on top.
    """

    rcm_loop: bool = True
    grasp_pose_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grasp_jitter_m: float = 0.0
    monitors: tuple[Monitor, ...] = ()
    perception: Literal["vision", "ground-truth"] = "vision"
    free_space: FreeSpaceOptions = field(default_factory=FreeSpaceOptions)


@dataclass(slots=True)
class PhysicsContext:
    """The state the phases of one physics run share.

    Attributes:
        scenario: The validated scenario (read only).
        options: The run's options (read only).
        world: The physics world every phase acts on.
        X_WI_rest: The instrument's resting pose before the pick (4, 4) (set by the builder;
            the place puts it back there).
        grasp: The grasp (set by ``pick``).
        X_EI: The instrument body in the flange frame as last measured (set by ``pick``,
            ``transport``, ``rcm_task`` and ``place``).
        roll: The roll of the tip frame about the shaft the task is planned with [rad] (set by
            ``transport``).
        setup: The port and tool-in-hand transform of the last task plan (set by
            ``transport`` and ``rcm_task``).
        plan: The task plan being executed (set by ``transport`` and ``rcm_task``).
        images: Images (H, W, 3) uint8 for the report, by name (set by the vision pick).
        X_WF: The port frame the task is planned with (4, 4) (set by ``register_port`` when
            ``[port] source = "vision"``; None: the scenario's ``port.X_WF``).
        fulcrum_estimate: The RCM loop's last estimate of the trocar point (3,) [m] in W, when
            it tracks it (set by :func:`~trocar.task.motion.follow`; None otherwise).
    """

    scenario: Scenario
    options: PhysicsOptions
    world: World
    X_WI_rest: FloatArray
    grasp: GraspResult | None = None
    X_EI: FloatArray | None = None
    roll: float = 0.0
    setup: PortSetup | None = None
    plan: TaskPlan | None = None
    images: dict[str, npt.NDArray[np.uint8]] = field(default_factory=dict)
    X_WF: FloatArray | None = None
    fulcrum_estimate: FloatArray | None = None


__all__ = ["INSTRUMENT", "PhysicsContext", "PhysicsOptions"]
