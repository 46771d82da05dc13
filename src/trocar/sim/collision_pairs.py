"""Which geom pairs of the OR scene the collision checker measures, and why the others do not count.

Every body of the scene is one *part*: ``link_1`` .. ``link_7`` (the arm), ``hand`` (the Barrett
hand, every body under ``bh_mount``), ``held`` (the instrument held in the hand, when there is
one) or ``scene`` (everything that does not move with q: floor, pedestal, robot base, tool table,
patient table, phantom with its port rims, the instruments lying on the table). A geom pair
counts unless its two parts appear in :data:`EXCLUSIONS`, each with its reason. Two kinds of
reason: the geoms overlap or touch by construction (neighbouring links, the grip), or their
distance does not depend on q, so that no motion can change it and it would only cap the
clearance at a constant (a link 6 sphere centred on the J7 axis, the fixed hand posture).
Everything else counts: every arm link from link 2 on, the hand and the held instrument against
the scene, the held instrument against links 1..5, the hand against links 1..5 and the
non-adjacent arm links against each other (self-collision).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.robots import bh282, iiwa14

IntArray = npt.NDArray[np.int64]

SCENE = "scene"
HAND = "hand"
HELD = "held"
LINKS = tuple(f"link_{i}" for i in range(1, iiwa14.N_JOINTS + 1))

_ADJACENT = "neighbouring links share a joint and overlap there by construction"
_ONE_BODY = "geoms of one rigid body"

#: Part pairs that do not count, with the reason (a one-element set is a part with itself).
EXCLUSIONS: dict[frozenset[str], str] = {
    frozenset({SCENE}): "the scene does not move with q: only the robot's distances can change",
    frozenset({"link_1", SCENE}): (
        "link 1 is a capsule on the J1 axis: it never moves, so its distance to the fixed scene is "
        "a constant (and it sits on the base by construction)"
    ),
    **{frozenset({a, b}): _ADJACENT for a, b in itertools.pairwise(LINKS)},
    **{frozenset({link}): _ONE_BODY for link in LINKS},
    frozenset({"link_4", "link_6"}): (
        "link 6 is a sphere centred at the wrist centre, a point fixed in link 4: constant distance"
    ),
    frozenset({"link_5", "link_7"}): (
        "the link 5 capsule reaches past the wrist centre into link 7 (the scene excludes it too)"
    ),
    frozenset({"link_6", HAND}): (
        "link 6 is a sphere centred on the J7 axis: constant distance to what link 7 carries"
    ),
    frozenset({"link_6", HELD}): (
        "link 6 is a sphere centred on the J7 axis: constant distance to what link 7 carries"
    ),
    frozenset({"link_7", HAND}): "the hand is bolted to the flange (no joint between them)",
    frozenset({"link_7", HELD}): "the held instrument is rigid with the flange (X_EI)",
    frozenset({HAND, HELD}): "fingers and palm touch the held instrument by design (the grip)",
    frozenset({HAND}): (
        "the hand's joints are fixed at hand_qpos: distances between its parts do not depend on q"
    ),
    frozenset({HELD}): _ONE_BODY,
}


def exclusion_reason(part_a: str, part_b: str) -> str | None:
    """Why a pair of parts does not count, or None when it counts."""
    return EXCLUSIONS.get(frozenset({part_a, part_b}))


def body_parts(model: mujoco.MjModel, held: str | None) -> list[str]:
    """The part of every body of the scene model (see the module docstring), by body id."""
    parts = [SCENE] * model.nbody
    for i, name in enumerate(LINKS, start=1):
        parts[model.body(f"iiwa_link_{i}").id] = name
    mount = model.body(bh282.MOUNT_BODY).id
    for b in range(model.nbody):
        ancestor = b
        while ancestor > 0 and ancestor != mount:
            ancestor = int(model.body_parentid[ancestor])
        if ancestor == mount:
            parts[b] = HAND
    if held is not None:
        parts[model.body(held).id] = HELD
    return parts


@dataclass(frozen=True, slots=True)
class PairSets:
    """The geom pairs that count, split for the checker's broad phase.

    Attributes:
        robot: Geom ids of the moving parts (arm links, hand, held instrument) (n_r,).
        scene: Geom ids of the scene (n_s,).
        robot_vs_scene: Whether robot geom k counts against the scene (n_r,) (all or none of it).
        self_pairs: Pairs of indices into ``robot`` that count (n_p, 2), lower index first.
    """

    robot: IntArray
    scene: IntArray
    robot_vs_scene: npt.NDArray[np.bool_]
    self_pairs: IntArray


def pair_sets(model: mujoco.MjModel, held: str | None) -> PairSets:
    """Classify the geoms of the scene model and list the pairs that count.

    Args:
        model: The scene model.
        held: Name of the held instrument body, or None.

    Returns:
        The pair sets.
    """
    parts = body_parts(model, held)
    geom_part = [parts[int(model.geom_bodyid[g])] for g in range(model.ngeom)]
    # Visual-only geoms (contype = conaffinity = 0, e.g. the instruments' code bands) never touch.
    solid = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    robot = np.array([g for g in solid if geom_part[g] != SCENE], dtype=np.int64)
    scene = np.array([g for g in solid if geom_part[g] == SCENE], dtype=np.int64)
    vs_scene = np.array([exclusion_reason(geom_part[g], SCENE) is None for g in robot])
    self_pairs = [
        (i, j)
        for i in range(robot.size)
        for j in range(i + 1, robot.size)
        if exclusion_reason(geom_part[robot[i]], geom_part[robot[j]]) is None
    ]
    return PairSets(
        robot=robot,
        scene=scene,
        robot_vs_scene=vs_scene,
        self_pairs=np.array(self_pairs, dtype=np.int64).reshape(-1, 2),
    )
