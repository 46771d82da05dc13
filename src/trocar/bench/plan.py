"""Benchmark of the free-space planner in the OR scene (``trocar bench plan``).

**Random queries.** Query k draws a start and a goal uniformly in the joint box until both are
valid for the planner (clearance >= 10 mm from the MuJoCo checker, manipulability >= the floor);
the goal's q4 takes the start's sign, because configurations on opposite sides of the elbow
singularity q4 = 0 cannot be joined under any manipulability floor (the planner says so without
searching). Odd queries hold ``instrument_1`` in the hand at the tool-in-hand transform of its
top-down grasp: ``X_EI = (X_WB fk(q_grasp))^-1 X_WI`` (the instrument's body pose in the flange
frame when the hand closes on it where it lies, ``X_WI`` its scene pose), with a 0.6 m lever in
the re-check (measured farthest instrument point 0.51 m from the flange); even queries carry the
open hand only (0.25 m lever; measured 0.22 m). RRTConnect plans every query; RRT* plans, under
the same budget, the queries whose straight line is blocked (on the others both planners return
the straight line), at most ``rrtstar_queries`` of them, since it always uses its whole budget.

**Task moves** of rp3b, the free-space moves of the physics run (the seed's Table II phases):
home -> pregrasp of ``instrument_1`` (as the grasp planner picks it), lift -> approach start
above port F2 (instrument held), approach start -> above the place pose (after the retraction),
place -> home (hand open). Home is the scenario's start pose, on the grasps' side of q4 = 0.

**Checks.** ``collisions_on_recheck`` counts returned paths with a negative clearance on the
planner's re-check (states <= 1 mm of arm motion apart) or on an independent check of the timed
path every 10 ms; it must be 0.
"""

from __future__ import annotations

import csv
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk, manipulability, warm_up
from trocar.planning.freespace import FreeSpaceOptions, FreeSpacePlan, plan_free
from trocar.planning.grasp import plan_place, plan_top_down_grasp
from trocar.robots import bh282, iiwa14, scene
from trocar.scenario import load_scenario, resolve_scenario
from trocar.scenario.parts import DEFAULT_START_Q
from trocar.task.plans import ROLL_OFFSETS, plan_task, task_limits

if TYPE_CHECKING:
    from trocar.sim.collision import CollisionChecker

#: The instrument held in half of the queries and in the task moves.
HELD = "instrument_1"
#: Re-check levers: farthest point from the flange of the open hand / the held instrument [m].
HAND_LEVER_M, INSTRUMENT_LEVER_M = 0.25, 0.6
#: Period of the dumped paths and of the independent collision check [s].
DUMP_PERIOD_S = 0.01
#: Table II of the seed (RRTConnect, mean planning time [s]).
PAPER_TABLE_II_S = {
    "elbow-up start pose": 0.1742,
    "elbow-up preparation path": 0.1170,
    "approach fulcrum 2": 0.1164,
}


def held_transform() -> FloatArray:
    """``X_EI`` of :data:`HELD` grasped top-down where it lies (see the module docstring)."""
    k = scene.INSTRUMENT_NAMES.index(HELD)
    grasp = plan_top_down_grasp(scene.X_WI[k], like=_home())
    return np.asarray(np.linalg.inv(scene.X_WB @ fk(grasp.q[1])) @ scene.X_WI[k])


def _home() -> FloatArray:
    """The default start pose of a scenario (home)."""
    return np.asarray(DEFAULT_START_Q, dtype=np.float64)


@cache
def _checker(held: bool) -> CollisionChecker:
    from trocar.sim.collision import CollisionChecker

    return CollisionChecker(held=HELD, X_EI=held_transform()) if held else CollisionChecker()


def _valid(q: FloatArray, checker: CollisionChecker, options: FreeSpaceOptions) -> bool:
    m = float(manipulability(q))
    return m >= options.manipulability_floor and checker.is_valid(q, options.clearance)


def random_queries(n: int, seed: int) -> list[tuple[FloatArray, FloatArray, bool]]:
    """``n`` seeded (start, goal, held) triples of valid configurations (module docstring)."""
    rng = np.random.default_rng(seed)
    options = FreeSpaceOptions()
    out = []
    for k in range(n):
        held = k % 2 == 1
        ends: list[FloatArray] = []
        while len(ends) < 2:
            q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX)
            if ends:
                q[3] = np.copysign(q[3], ends[0][3])
            if _valid(q, _checker(held), options):
                ends.append(q)
        out.append((ends[0], ends[1], held))
    return out


def _plan_one(job: tuple[FloatArray, FloatArray, bool, FreeSpaceOptions]) -> dict[str, Any]:
    start, goal, held, options = job
    lever = INSTRUMENT_LEVER_M if held else HAND_LEVER_M
    plan = plan_free(start, goal, _checker(held), options=replace(options, lever_m=lever))
    return _row(plan, _checker(held))


def _row(plan: FreeSpacePlan, checker: CollisionChecker) -> dict[str, Any]:
    row: dict[str, Any] = {
        "success": plan.success,
        "reason": plan.reason,
        "plan_ms": plan.planning_time_s * 1e3,
        "recheck_ms": plan.recheck_s * 1e3,
        "direct": plan.direct,
        "tries": plan.tries,
        "checks": plan.checks,
        "path_length_rad": plan.path_length_rad,
        "straight_length_rad": plan.straight_length_rad,
        "min_clearance_m": plan.min_clearance_m,
        "collision": False,
        "t": None,
        "q": None,
    }
    if plan.trajectory is not None:
        timed = plan.trajectory
        t = np.append(np.arange(0.0, timed.duration, DUMP_PERIOD_S), timed.duration)
        q = timed.sample(t)[0]
        sampled = min(checker.clearance(np.ascontiguousarray(x)) for x in q)
        row.update(collision=bool(min(sampled, plan.min_clearance_m) < 0.0), t=t, q=q)
        row["duration_s"] = timed.duration
    return row


def _summary(rows: list[dict[str, Any]], budget_s: float) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    plan_ms = np.array([r["plan_ms"] for r in rows]) if rows else np.array([np.nan])
    ratio = [r["path_length_rad"] / r["straight_length_rad"] for r in ok]
    failures: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            key = str(r["reason"]).split(":")[0]
            failures[key] = failures.get(key, 0) + 1
    return {
        "queries": len(rows),
        "budget_s": budget_s,
        "success_rate": len(ok) / len(rows) if rows else None,
        "plan_ms_median": float(np.median(plan_ms)),
        "plan_ms_p95": float(np.percentile(plan_ms, 95)),
        "recheck_ms_median": float(np.median([r["recheck_ms"] for r in ok])) if ok else None,
        "checks_median": float(np.median([r["checks"] for r in ok])) if ok else None,
        "path_length_ratio": float(np.median(ratio)) if ratio else None,
        "min_clearance_m": float(min(r["min_clearance_m"] for r in ok)) if ok else None,
        "collisions_on_recheck": sum(bool(r["collision"]) for r in ok),
        "direct_rate": sum(bool(r["direct"]) for r in rows) / len(rows) if rows else None,
        "failures": failures,
    }


def task_moves(options: FreeSpaceOptions) -> dict[str, Any]:
    """Plan the rp3b task moves of the module docstring; one row per move."""
    sc = load_scenario(resolve_scenario("rp3b"))
    limits = task_limits(sc)
    o = replace(
        options, joint_speed=limits.joint_speed, joint_acceleration=limits.joint_acceleration
    )
    home = np.asarray(sc.motion.start_q, dtype=np.float64)
    k = scene.INSTRUMENT_NAMES.index(HELD)
    grasp = plan_top_down_grasp(scene.X_WI[k], like=home)
    X_EI = held_transform()
    plan, _, _ = plan_task(sc, grasp.q[2], np.asarray(scene.X_WB), X_EI, ROLL_OFFSETS)
    approach = plan.trajectory.segments[0].q_end if plan.success else None
    place = plan_place(scene.X_WI[k], np.linalg.inv(bh282.X_EH) @ X_EI, like=home)
    moves: list[tuple[str, FloatArray, FloatArray | None, bool]] = [
        ("home -> pregrasp", home, grasp.q[0], False),
        ("lift -> approach start (port F2)", grasp.q[2], approach, True),
        (
            "approach start -> above place",
            approach if approach is not None else home,
            place.q[0],
            True,
        ),
        ("place -> home", place.q[2], home, False),
    ]
    out: dict[str, Any] = {"paper_table_ii_s": PAPER_TABLE_II_S}
    for name, a, b, held in moves:
        if b is None:
            out[name] = {"success": False, "reason": "the task planner found no approach pose"}
            continue
        lever = INSTRUMENT_LEVER_M if held else HAND_LEVER_M
        free = plan_free(a, b, _checker(held), options=replace(o, lever_m=lever))
        row = _row(free, _checker(held))
        row["manipulability_ends"] = [float(manipulability(a)), float(manipulability(b))]
        out[name] = {key: v for key, v in row.items() if key not in ("t", "q")}
    return out


def _dump(directory: Path, jobs: list[Any], rows: list[dict[str, Any]], planner: str) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    with (directory / f"{planner}_index.csv").open("w", newline="") as handle:
        index = csv.writer(handle)
        index.writerow(
            ["query", "held", "success", "reason", "file"]
            + [f"start_q{j}" for j in range(1, 8)]
            + [f"goal_q{j}" for j in range(1, 8)]
        )
        for k, (job, row) in enumerate(zip(jobs, rows, strict=True)):
            name = f"{planner}_{k:04d}.csv" if row["t"] is not None else ""
            index.writerow([k, job[2], row["success"], row["reason"], name, *job[0], *job[1]])
            if name:
                with (directory / name).open("w", newline="") as path_file:
                    out = csv.writer(path_file)
                    out.writerow(["t"] + [f"q{j}" for j in range(1, 8)])
                    for t, q in zip(row["t"], row["q"], strict=True):
                        out.writerow([f"{t:.6f}", *(f"{x:.9f}" for x in q)])


def run_plan_benchmark(
    *,
    queries: int = 300,
    rrtstar_queries: int = 40,
    budget_s: float = 1.0,
    seed: int = 0,
    processes: int = 2,
    dump: Path | None = None,
) -> dict[str, Any]:
    """Run the benchmark (see the module docstring) and return a JSON-serialisable dict.

    Args:
        queries: Random queries planned by RRTConnect.
        rrtstar_queries: Most blocked queries also planned by RRT* (it uses its whole budget).
        budget_s: Search budget per try, both planners [s].
        seed: Seed of the queries; query k plans with planner seed ``seed + k``.
        processes: Worker processes.
        dump: Directory for one CSV per query (``t, q1..q7``) and an index CSV per planner.
    """
    warm_up()
    base = FreeSpaceOptions(budget_s=budget_s)
    triples = random_queries(queries, seed)
    jobs = [(a, b, held, replace(base, seed=seed + k)) for k, (a, b, held) in enumerate(triples)]
    with ProcessPoolExecutor(max_workers=processes) as pool:
        rows = list(pool.map(_plan_one, jobs))
        blocked = [k for k, r in enumerate(rows) if not r["direct"]][:rrtstar_queries]
        star_jobs = [_with_planner(jobs[k], "rrtstar") for k in blocked]
        star_rows = list(pool.map(_plan_one, star_jobs))
    connect_blocked = _summary([rows[k] for k in blocked], budget_s)
    result: dict[str, Any] = {"seed": seed, **_summary(rows, budget_s)}
    result["per_planner"] = {
        "rrtconnect": _summary(rows, budget_s),
        "rrtconnect_on_rrtstar_queries": connect_blocked,
        "rrtstar": _summary(star_rows, budget_s),
    }
    result["rrtstar_note"] = (
        f"RRT* ran on the first {len(blocked)} queries whose straight line is blocked"
        f" (at most {rrtstar_queries}); it searches its whole {budget_s:g} s budget per try"
    )
    result["task_moves"] = task_moves(base)
    if dump is not None:
        _dump(dump, jobs, rows, "rrtconnect")
        _dump(dump, star_jobs, star_rows, "rrtstar")
    return result


def _with_planner(job: tuple[Any, ...], planner: str) -> tuple[Any, ...]:
    """The same query with another planner."""
    a, b, held, options = job
    return a, b, held, replace(options, planner=planner)
