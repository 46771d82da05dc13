"""trocar bench plan on a handful of queries, and the free-space planner in the real OR scene."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from trocar.bench.plan import (
    HAND_LEVER_M,
    HELD,
    INSTRUMENT_LEVER_M,
    held_transform,
    random_queries,
    run_plan_benchmark,
)
from trocar.kinematics import fk
from trocar.planning.freespace import FreeSpaceOptions, plan_free
from trocar.robots import scene
from trocar.sim.collision import CollisionChecker


def _reach(checker: CollisionChecker, q: np.ndarray) -> float:
    """Farthest point of any geom below the flange body from the flange (bounding spheres) [m]."""
    m, d = checker.model, checker.data
    checker.clearance(q)
    link7 = m.body("iiwa_link_7").id

    def below(b: int) -> bool:
        while b > 0:
            if b == link7:
                return True
            b = int(m.body_parentid[b])
        return False

    flange = d.site_xpos[m.site("flange").id]
    geoms = [g for g in range(m.ngeom) if below(int(m.geom_bodyid[g]))]
    return max(float(np.linalg.norm(d.geom_xpos[g] - flange) + m.geom_rbound[g]) for g in geoms)


def test_the_recheck_levers_cover_the_hand_and_the_held_instrument() -> None:
    q = np.array([0.3, 0.4, 0.1, -1.0, 0.2, 0.8, 0.5])
    assert _reach(CollisionChecker(), q) <= HAND_LEVER_M
    assert _reach(CollisionChecker(held=HELD, X_EI=held_transform()), q) <= INSTRUMENT_LEVER_M


def test_the_held_transform_puts_the_instrument_where_it_lies_at_the_grasp() -> None:
    from trocar.planning.grasp import plan_top_down_grasp

    grasp = plan_top_down_grasp(scene.X_WI[0])
    X_WI = scene.X_WB @ fk(grasp.q[1]) @ held_transform()
    np.testing.assert_allclose(X_WI, scene.X_WI[0], atol=1e-12)


def test_a_blocked_query_in_the_or_scene_is_planned_around_the_obstacles() -> None:
    checker = CollisionChecker()
    options = FreeSpaceOptions(lever_m=HAND_LEVER_M)
    for start, goal, held in random_queries(12, seed=1):
        line = start + np.linspace(0.0, 1.0, 201)[:, None] * (goal - start)
        if held or min(checker.clearance(q) for q in line) >= options.clearance:
            continue
        plan = plan_free(start, goal, checker, options=options)
        assert plan.success, plan.reason
        assert not plan.direct
        timed = plan.trajectory
        assert timed is not None
        # Independent check every 1 ms: never closer than the re-check floor less its 1 mm step.
        q = timed.sample(np.arange(0.0, timed.duration, 1e-3))[0]
        assert min(checker.clearance(x) for x in q) >= 0.004
        return
    pytest.fail("no blocked query among the first 12")


def test_the_bench_runs_a_handful_of_queries_and_dumps_them(tmp_path: Path) -> None:
    result = run_plan_benchmark(
        queries=4, rrtstar_queries=1, budget_s=0.3, seed=0, processes=1, dump=tmp_path
    )
    for key in (
        "queries",
        "success_rate",
        "plan_ms_median",
        "plan_ms_p95",
        "path_length_ratio",
        "min_clearance_m",
        "collisions_on_recheck",
    ):
        assert key in result
        assert key in result["per_planner"]["rrtstar"]
    assert result["queries"] == 4
    assert result["collisions_on_recheck"] == 0
    assert result["success_rate"] == 1.0
    assert result["min_clearance_m"] >= 0.005
    moves = {k: v for k, v in result["task_moves"].items() if k != "paper_table_ii_s"}
    assert list(moves) == [
        "home -> pregrasp",
        "lift -> approach start (port F2)",
        "approach start -> above place",
        "place -> home",
    ]
    for name, move in moves.items():
        assert move["success"], f"{name}: {move['reason']}"
        assert move["min_clearance_m"] >= 0.005
        assert not move["collision"]
    with (tmp_path / "rrtconnect_index.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4
    assert [r["held"] for r in rows] == ["False", "True", "False", "True"]
    with (tmp_path / rows[0]["file"]).open() as handle:
        reader = csv.reader(handle)
        header = next(reader)
        first = next(reader)
    assert header == ["t", "q1", "q2", "q3", "q4", "q5", "q6", "q7"]
    assert float(first[0]) == 0.0
    start = [float(rows[0][f"start_q{j}"]) for j in range(1, 8)]
    np.testing.assert_allclose([float(x) for x in first[1:]], start, atol=1e-9)
