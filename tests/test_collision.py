"""The collision checker measures the right pairs, with the right distances, on its own model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.errors import ShapeError, TrocarError, UnknownNameError
from trocar.geometry.se3 import invert_pose, translation
from trocar.kinematics import fk, joint_frames
from trocar.planning.grasp import GraspGeometry, plan_top_down_grasp
from trocar.robots import iiwa14, instrument, scene
from trocar.scenario.parts import DEFAULT_START_Q
from trocar.sim import collision_pairs
from trocar.sim.collision import CollisionChecker, Proximity

# The rp3b grasp: the instrument's shaft along -x_E, its body origin 95 mm down the flange axis.
X_ET = np.array(
    [[0.0, 0.0, -1.0, -0.49], [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.095], [0.0, 0.0, 0.0, 1.0]]
)
X_EI = X_ET @ invert_pose(translation(instrument.P_IT))
# Every instrument 5 m away on the floor: only the table is under the hand.
AWAY = {name: translation([5.0, float(k), 0.05]) for k, name in enumerate(scene.INSTRUMENT_NAMES)}
# Elbow (q4) and wrist (q6) folded to their limits: the open hand's finger 2 hits the upper arm.
FOLDED = np.array([2.26, -0.22, -1.5, 2.09, -0.1, -1.97, 1.73])


@pytest.fixture(scope="module")
def checker() -> CollisionChecker:
    return CollisionChecker()


@pytest.fixture(scope="module")
def holding() -> CollisionChecker:
    return CollisionChecker(held="instrument_2", X_EI=X_EI, distmax=0.1)


@pytest.fixture(scope="module")
def bare_table() -> CollisionChecker:
    return CollisionChecker(instrument_poses=AWAY)


def random_q(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(n, 7))


def hand_over_bare_table(gap: float) -> np.ndarray:
    """A top-down grasp pose over the table centre with the palm face ``gap`` above a handle top."""
    X_WI = np.array(scene.X_WI[1])
    X_WI[:3, 3] = [-0.3, -0.62, scene.INSTRUMENT_Z]
    plan = plan_top_down_grasp(X_WI, geometry=GraspGeometry(gap=gap))
    assert plan.success
    return np.asarray(plan.q[1])


def lowest_robot_point(c: CollisionChecker) -> float:
    """Lowest point [m] of the arm and hand geoms, from their poses and sizes (no distance code)."""
    m, d = c.model, c.data
    lowest = np.inf
    for g in range(m.ngeom):
        if not m.body(m.geom_bodyid[g]).name.startswith(("bh_", "iiwa_link")):
            continue
        R, p, s = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], m.geom_size[g]
        kind = m.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            z = p[2] - np.abs(R[2]) @ s
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            z = p[2] - abs(R[2, 2]) * s[1] - s[0] * np.hypot(R[2, 0], R[2, 1])
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = p[2] - abs(R[2, 2]) * s[1] - s[0]
        else:
            z = p[2] - s[0]
        lowest = min(lowest, float(z))
    return lowest


def all_counted_distances(c: CollisionChecker, held: str | None) -> float:
    """The clearance by brute force: every counted pair through mj_geomDistance."""
    sets = collision_pairs.pair_sets(c.model, held)
    pairs = [(sets.robot[k], s) for k in np.flatnonzero(sets.robot_vs_scene) for s in sets.scene]
    pairs += [(sets.robot[a], sets.robot[b]) for a, b in sets.self_pairs]
    values = [
        mujoco.mj_geomDistance(c.model, c.data, int(a), int(b), c.distmax, None) for a, b in pairs
    ]
    return min(c.distmax, *values)


def test_the_hand_over_the_table_is_as_far_as_its_lowest_point_is_above_the_table_top(
    bare_table: CollisionChecker,
) -> None:
    for gap in (0.0, 0.01, 0.02):
        clearance = bare_table.clearance(hand_over_bare_table(gap))
        expected = lowest_robot_point(bare_table) - scene.TABLE_TOP_Z
        assert 0.0 < expected < bare_table.distmax
        assert clearance == pytest.approx(expected, abs=1e-9)


def test_lowering_the_hand_by_10_mm_lowers_the_clearance_by_10_mm(
    bare_table: CollisionChecker,
) -> None:
    high = bare_table.clearance(hand_over_bare_table(0.02))
    low = bare_table.clearance(hand_over_bare_table(0.01))
    assert high - low == pytest.approx(0.010, abs=1e-9)
    assert bare_table.closest(hand_over_bare_table(0.01)).body2 == "tool_table"


def test_the_folded_elbow_distance_of_link_2_to_link_4_is_the_capsule_distance() -> None:
    c = CollisionChecker(distmax=0.3)
    q = np.array([0.0, 0.5, 0.0, 2.09, 0.0, 0.0, 0.0])
    frames = scene.X_WB @ joint_frames(q)
    a0, a1 = ((frames[1] @ np.array([0.0, y, 0.0, 1.0]))[:3] for y in (0.0, -0.22))
    b0, b1 = ((frames[3] @ np.array([0.0, y, 0.0, 1.0]))[:3] for y in (0.0, 0.2))
    s = np.linspace(0.0, 1.0, 4001)[:, None]
    axes = np.linalg.norm((a0 + s * (a1 - a0))[:, None] - (b0 + s * (b1 - b0))[None], axis=2)
    expected = axes.min() - 0.07 - 0.065  # capsule radii of links 2 and 4
    proximity = c.closest(q)
    assert (proximity.body1, proximity.body2) == ("iiwa_link_2", "iiwa_link_4")
    assert proximity.distance == pytest.approx(expected, abs=1e-6)
    assert c.clearance(q) == pytest.approx(expected, abs=1e-6)


def test_the_clearance_is_the_minimum_over_every_counted_pair(
    checker: CollisionChecker, holding: CollisionChecker
) -> None:
    for c, held in ((checker, None), (holding, "instrument_2")):
        for q in random_q(15, seed=1):
            assert c.clearance(q) == pytest.approx(all_counted_distances(c, held), abs=1e-12)


def test_is_valid_agrees_with_the_clearance(checker: CollisionChecker) -> None:
    for q in random_q(200, seed=2):
        clearance = checker.clearance(q)
        for threshold in (-0.01, 0.0, 0.01, 0.03):
            assert checker.is_valid(q, threshold) == (clearance >= threshold)


def test_an_arm_folded_into_the_phantom_has_negative_clearance(checker: CollisionChecker) -> None:
    q = np.array([0.0, 1.2, 0.0, -1.2, 0.0, 1.0, 0.0])
    assert checker.clearance(q) < -0.01
    assert not checker.is_valid(q, 0.0)
    assert checker.closest(q).body2 == "phantom"


def test_the_scenario_start_pose_is_clear_by_more_than_10_mm(checker: CollisionChecker) -> None:
    assert checker.clearance(DEFAULT_START_Q) >= 0.01
    assert checker.is_valid(DEFAULT_START_Q, 0.01)


def test_every_pregrasp_is_clear_and_a_closed_hand_at_the_grasp_touches_the_handle(
    checker: CollisionChecker,
) -> None:
    flex = 1.07  # just past the free-motion flex at which the fingertips meet the handle [rad]
    closed = CollisionChecker(hand_qpos=[0.0, flex, flex / 3, 0.0, flex, flex / 3, flex, flex / 3])
    for name, X_WI in zip(scene.INSTRUMENT_NAMES, scene.X_WI, strict=True):
        plan = plan_top_down_grasp(X_WI)
        assert checker.is_valid(plan.q[0], 0.01)
        assert closed.clearance(plan.q[1]) < 0.0
        assert closed.closest(plan.q[1]).body2 == name


def test_a_folded_elbow_and_wrist_collide_with_the_robot_itself(checker: CollisionChecker) -> None:
    proximity = checker.closest(FOLDED)
    assert proximity.distance < -0.005
    assert proximity.body1 == "iiwa_link_2"
    assert proximity.body2 is not None
    assert proximity.body2.startswith("bh_")


def test_the_held_instrument_moves_with_the_flange_at_X_EI(holding: CollisionChecker) -> None:
    m, d = holding.model, holding.data
    for q in random_q(5, seed=3):
        holding.clearance(q)
        X_WI = scene.X_WB @ fk(q) @ X_EI
        for geom in ("instrument_2_handle", "instrument_2_shaft"):
            g = m.geom(geom).id
            assert m.geom_bodyid[g] == m.body("instrument_2").id
            p_IG = m.geom_pos[g]  # the geom in the instrument body frame (no rotation)
            np.testing.assert_allclose(d.geom_xpos[g], X_WI[:3, :3] @ p_IG + X_WI[:3, 3], atol=1e-9)
            np.testing.assert_allclose(d.geom_xmat[g].reshape(3, 3), X_WI[:3, :3], atol=1e-9)


def test_the_held_instrument_does_not_count_against_the_hand_but_counts_against_the_table(
    holding: CollisionChecker,
) -> None:
    m, d = holding.model, holding.data
    holding.clearance(DEFAULT_START_Q)
    grip = min(
        mujoco.mj_geomDistance(m, d, m.geom(a).id, m.geom(b).id, 1.0, None)
        for a in ("bh_palm_geom", "bh_f1_distal_geom", "bh_f2_distal_geom", "bh_f3_distal_geom")
        for b in ("instrument_2_handle",)
    )
    assert grip < holding.clearance(DEFAULT_START_Q) - 0.03
    pressed = plan_top_down_grasp(scene.X_WI[1], geometry=GraspGeometry(gap=0.0)).q[1]
    proximity = holding.closest(pressed)
    assert (proximity.body1, proximity.body2) == ("instrument_2", "tool_table")
    assert proximity.distance == pytest.approx(-0.025, abs=1e-6)  # handle 25 mm into the top


def test_the_other_instruments_count_against_the_hand() -> None:
    plan = plan_top_down_grasp(scene.X_WI[0])
    X_WI = np.array(scene.X_WI[2])
    X_WI[:3, :3] = scene.X_WI[0][:3, :3]
    X_WI[:3, 3] = plan.X_WH[0][:3, 3] + [0.0, 0.0, -0.05]  # right under the pregrasp palm
    c = CollisionChecker(instrument_poses={"instrument_3": X_WI})
    proximity = c.closest(plan.q[0])
    assert proximity.distance < 0.0
    assert proximity.body2 == "instrument_3"


def test_pairs_left_out_for_a_constant_distance_keep_it_and_counted_self_pairs_vary(
    holding: CollisionChecker,
) -> None:
    m, d = holding.model, holding.data
    parts = collision_pairs.body_parts(m, "instrument_2")
    robot = [g for g in range(m.ngeom) if parts[m.geom_bodyid[g]] != collision_pairs.SCENE]
    constant = {
        frozenset(p)
        for p in (("link_4", "link_6"), ("link_6", "hand"), ("link_6", "held"), ("hand",))
    }
    samples: dict[tuple[int, int], list[float]] = {}
    for q in random_q(12, seed=4):
        holding.clearance(q)
        for i, a in enumerate(robot):
            for b in robot[i + 1 :]:
                pa, pb = parts[m.geom_bodyid[a]], parts[m.geom_bodyid[b]]
                if (
                    frozenset({pa, pb}) in constant
                    or collision_pairs.exclusion_reason(pa, pb) is None
                ):
                    value = mujoco.mj_geomDistance(m, d, a, b, 10.0, None)
                    samples.setdefault((a, b), []).append(value)
    for (a, b), values in samples.items():
        pa, pb = parts[m.geom_bodyid[a]], parts[m.geom_bodyid[b]]
        spread = np.ptp(values)
        if frozenset({pa, pb}) in constant:
            assert spread < 1e-9, (m.geom(a).name, m.geom(b).name)
        else:
            assert spread > 1e-4, (m.geom(a).name, m.geom(b).name)


def test_every_exclusion_has_a_reason() -> None:
    for parts, reason in collision_pairs.EXCLUSIONS.items():
        assert 1 <= len(parts) <= 2
        assert len(reason) > 20


def test_the_checker_never_builds_or_reads_a_physics_world(monkeypatch: pytest.MonkeyPatch) -> None:
    import trocar.sim.scene
    import trocar.sim.world

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the checker built a physics or scene model of its own kind")

    monkeypatch.setattr(trocar.sim.world.World, "__init__", refuse)
    monkeypatch.setattr(trocar.sim.scene.SceneModel, "__init__", refuse)
    c = CollisionChecker(held="instrument_1", X_EI=X_EI)
    assert c.is_valid(DEFAULT_START_Q, 0.0)
    assert c.model.nq == 7 + 8 + 3 * 7  # arm, hand, three free instruments: its own model


def test_the_proximity_names_the_parts_and_the_millimetres(checker: CollisionChecker) -> None:
    proximity = checker.closest(FOLDED)
    assert isinstance(proximity, Proximity)
    assert proximity.point1 is not None
    assert proximity.point2 is not None
    assert np.linalg.norm(proximity.point2 - proximity.point1) == pytest.approx(
        abs(proximity.distance), abs=1e-6
    )
    text = str(proximity)
    assert "iiwa_link_2" in text
    assert "mm" in text
    assert str(checker.closest(DEFAULT_START_Q)) == "nothing is within 50.0 mm"


def test_misuse_names_what_is_allowed() -> None:
    with pytest.raises(UnknownNameError, match="instrument_1"):
        CollisionChecker(held="scalpel", X_EI=X_EI)
    with pytest.raises(TrocarError, match="X_EI"):
        CollisionChecker(held="instrument_1")
    with pytest.raises(TrocarError, match="X_EI"):
        CollisionChecker(X_EI=X_EI)
    with pytest.raises(UnknownNameError, match="allowed"):
        CollisionChecker(instrument_poses={"scalpel": np.eye(4)})
    with pytest.raises(TrocarError, match="rigid"):
        CollisionChecker(instrument_poses={"instrument_1": 2.0 * np.eye(4)})
    with pytest.raises(TrocarError, match="joint ranges"):
        CollisionChecker(hand_qpos=np.full(8, -1.0))
    with pytest.raises(ShapeError, match="hand_qpos"):
        CollisionChecker(hand_qpos=np.zeros(4))
    with pytest.raises(TrocarError, match="distmax"):
        CollisionChecker(distmax=0.0)
    c = CollisionChecker()
    with pytest.raises(ShapeError, match="7 finite"):
        c.clearance(np.zeros(6))
    with pytest.raises(TrocarError, match="distmax"):
        c.is_valid(DEFAULT_START_Q, 0.2)
