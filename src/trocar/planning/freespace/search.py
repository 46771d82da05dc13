"""The OMPL search in the 7-D joint box and OMPL's path simplification.

The state space is ``ompl.base.RealVectorStateSpace(7)`` bounded by the joint limits; its
distance is the joint-space L2 norm [rad]. The validity checker is a Python callable
(:class:`~trocar.planning.freespace.validity.StateValidity` on the state's 7 values); OMPL's
discrete motion validator checks an edge at ``ceil(length / resolution)`` states, which is set
through ``setStateValidityCheckingResolution(resolution / max_extent)``.

Steps of one try:

1. the straight edge start -> goal is checked first (unless a re-check has rejected it); when
   valid it is the path (no search);
2. otherwise the planner (``RRTConnect``, or ``RRTstar`` with the path-length objective, which
   searches until the budget ends) runs for at most ``budget_s``; only exact solutions count;
3. OMPL's ``PathSimplifier`` shortcuts the path with a fixed amount of work (vertex reduction,
   random partial shortcuts, which replace a stretch of the path by a straight line in a subset
   of the joints, reduction again, collapse of close vertices; every new edge is
   motion-checked). Its full ``simplify`` took 3-10 times as many checks for paths about 5 %
   shorter, measured on the blocked test query.

OMPL draws its random numbers from generators whose seeds come from one global seed generator;
``ompl.util.RNG.setSeed`` re-seeds it, and every generator created afterwards (the planner's
state sampler, the simplifier's) is then reproducible, so a try re-seeds before building its
planner: the same seed gives the same path whenever the search finishes within its budget.
OMPL reports re-seeding after the first draw as an error although it works; that one message is
silenced, and OMPL's information messages are held back to warnings during a search. OMPL
ignores the seed 0, so seed s becomes ``1 + s mod (2^31 - 1)``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from trocar.geometry.arrays import FloatArray
from trocar.planning.freespace.options import PlannerName
from trocar.planning.freespace.validity import StateValidity
from trocar.robots import iiwa14

# Partial shortcut attempts, and attempts in a row without gain before stopping. Measured on the
# 23 blocked queries among the first 80 of `trocar bench plan` (all planned): 60 / 15 took a
# median 157 ms (p95 191 ms) for paths a median 1.041 times the straight line; 20 / 5 took 65 ms
# (p95 100 ms) for 1.071; 10 / 3 and none gave the same as 20 / 5.
_SHORTCUT_STEPS, _SHORTCUT_EMPTY_STEPS = 20, 5


@dataclass(frozen=True)
class SearchResult:
    """Outcome of one OMPL try.

    Attributes:
        found: Whether an exact path was found within the budget.
        direct: Whether the straight edge start -> goal was valid (no search ran).
        raw: The planner's path [rad] (m, 7) (empty when not found).
        waypoints: The simplified path [rad] (m', 7) (empty when not found).
        search_s: Time of the edge check and the search [s].
        simplify_s: Time of the simplification [s].
    """

    found: bool
    direct: bool
    raw: FloatArray
    waypoints: FloatArray
    search_s: float
    simplify_s: float


def seed_ompl(seed: int) -> None:
    """Re-seed OMPL's global seed generator (see the module docstring)."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(1 + seed % (2**31 - 1))
    finally:
        ou.setLogLevel(level)


def _space() -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(iiwa14.N_JOINTS)
    bounds = ob.RealVectorBounds(iiwa14.N_JOINTS)
    for j in range(iiwa14.N_JOINTS):
        bounds.setLow(j, float(iiwa14.Q_MIN[j]))
        bounds.setHigh(j, float(iiwa14.Q_MAX[j]))
    space.setBounds(bounds)
    return space


def _state(space: ob.RealVectorStateSpace, q: FloatArray) -> ob.State:
    state = space.allocState()
    for j in range(iiwa14.N_JOINTS):
        state[j] = float(q[j])
    return state


def _path_array(path: og.PathGeometric) -> FloatArray:
    return np.array(
        [[path.getState(k)[j] for j in range(iiwa14.N_JOINTS)] for k in range(path.getStateCount())]
    )


def _shortcut(simplifier: og.PathSimplifier, path: og.PathGeometric) -> None:
    """Vertex reduction, random partial shortcuts, reduction again, collapse of close vertices.

    A fixed amount of work (no time limit, so the result depends only on the seed): 20 partial
    shortcut attempts, stopping after 5 in a row that do not shorten the path.
    """
    simplifier.reduceVertices(path)
    simplifier.partialShortcutPath(path, _SHORTCUT_STEPS, _SHORTCUT_EMPTY_STEPS)
    simplifier.reduceVertices(path)
    simplifier.collapseCloseVertices(path)


def search(
    start: FloatArray,
    goal: FloatArray,
    validity: StateValidity,
    *,
    direct: bool,
    planner: PlannerName,
    budget_s: float,
    seed: int,
    step: float,
    resolution: float,
    max_checks: int | None = None,
) -> SearchResult:
    """One try: direct edge, else search, then simplification (see the module docstring).

    Args:
        start: Start configuration [rad] (7,), valid.
        goal: Goal configuration [rad] (7,), valid.
        validity: The state validity test.
        direct: Whether to try the straight edge before searching.
        planner: ``"rrtconnect"`` or ``"rrtstar"``.
        budget_s: Time limit of the search [s].
        seed: OMPL seed of this try.
        step: The planner's range, its longest extension [rad].
        resolution: Joint-space distance between checked states on an edge [rad].
        max_checks: Most validity checks of the search (None: the time budget only).

    Returns:
        The result; the first and last waypoints are exactly start and goal.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        seed_ompl(seed)
        t0 = time.perf_counter()
        space = _space()
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(
            lambda s: validity(np.array([s[j] for j in range(iiwa14.N_JOINTS)]))
        )
        info = setup.getSpaceInformation()
        info.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        algorithm = og.RRTConnect(info) if planner == "rrtconnect" else og.RRTstar(info)
        algorithm.setRange(step)
        setup.setPlanner(algorithm)
        s_start, s_goal = _state(space, start), _state(space, goal)
        setup.setStartAndGoalStates(s_start, s_goal)
        setup.setup()
        if direct and info.checkMotion(s_start, s_goal):
            line = np.array([start, goal])
            elapsed = time.perf_counter() - t0
            return SearchResult(True, True, line, line, elapsed, 0.0)
        if max_checks is None:
            setup.solve(budget_s)
        else:
            first = validity.calls
            counted = ob.PlannerTerminationCondition(lambda: validity.calls - first >= max_checks)
            setup.solve(
                ob.plannerOrTerminationCondition(
                    ob.timedPlannerTerminationCondition(budget_s), counted
                )
            )
        search_s = time.perf_counter() - t0
        empty = np.empty((0, iiwa14.N_JOINTS))
        if not setup.haveExactSolutionPath():
            return SearchResult(False, False, empty, empty, search_s, 0.0)
        path = setup.getSolutionPath()
        raw = _path_array(path)
        t1 = time.perf_counter()
        _shortcut(og.PathSimplifier(info), path)
        waypoints = _path_array(path)
        waypoints[0], waypoints[-1] = start, goal
        raw[0], raw[-1] = start, goal
        return SearchResult(True, False, raw, waypoints, search_s, time.perf_counter() - t1)
    finally:
        ou.setLogLevel(level)
