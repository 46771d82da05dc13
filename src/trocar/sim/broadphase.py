"""Broad phase of the collision checker: axis-aligned boxes shortlist the geom pairs to measure.

The scene does not move in the checker, so its geoms' world boxes are computed once and grouped
into leaves of at most :data:`LEAF_SIZE` geoms by recursive median splits of their centres along
the longest axis (the 499 phantom boxes, most of them small rim pieces, become about 60 leaves).
Per query, each robot geom's world box is ``c_W = p + R c_G``, ``h_W = |R| h_G`` from MuJoCo's
local box ``geom_aabb`` (c_G, h_G) and the geom pose (p, R), grown by the distance of interest
``t``. A pair is a candidate when the grown robot box overlaps the scene leaf and then the scene
geom's box (or the other robot geom's box). Boxes contain their geoms, so the Euclidean distance
between two boxes is a lower bound of the distance between their geoms and no pair closer than
``t`` is ever dropped; the candidates come with that bound so that the narrow phase can visit
them nearest first and stop early.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.sim.collision_pairs import IntArray, PairSets

#: Most scene geoms per leaf.
LEAF_SIZE = 8
#: Half-extent [m] standing in for "unbounded" (the floor plane's box).
_FAR = 1.0e3


def scene_boxes(model: mujoco.MjModel, data: mujoco.MjData, geoms: IntArray) -> FloatArray:
    """World boxes (n, 2, 3) [m] (low and high corners) of geoms at the data's current poses.

    A plane is the half-space below it when its normal is world z, else all of space.
    """
    boxes = np.empty((geoms.size, 2, 3))
    for k, g in enumerate(geoms):
        R = data.geom_xmat[g].reshape(3, 3)
        p = data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            lo, hi = np.full(3, -_FAR), np.full(3, _FAR)
            if abs(R[2, 2]) > 1.0 - 1e-12:
                (hi if R[2, 2] > 0 else lo)[2] = p[2]
        else:
            c_G, h_G = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            c, h = p + R @ c_G, np.abs(R) @ h_G
            lo, hi = c - h, c + h
        boxes[k] = lo, hi
    return boxes


def _leaves(centres: FloatArray, index: IntArray) -> list[IntArray]:
    if index.size <= LEAF_SIZE:
        return [index]
    spread = np.ptp(centres[index], axis=0)
    order = index[np.argsort(centres[index, int(np.argmax(spread))], kind="stable")]
    half = order.size // 2
    return _leaves(centres, order[:half]) + _leaves(centres, order[half:])


class BroadPhase:
    """Shortlists the pairs of :class:`~trocar.sim.collision_pairs.PairSets` near each other.

    Args:
        model: The checker's scene model.
        data: Its data, with the scene (instruments on the table included) at its fixed poses.
        pairs: The pairs that count.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, pairs: PairSets) -> None:
        """Compute the scene's boxes and leaves and the robot geoms' local boxes."""
        self._data = data
        self._robot = pairs.robot
        self._scene = pairs.scene
        self._c_G = np.array(model.geom_aabb[pairs.robot, :3])
        self._h_G = np.array(model.geom_aabb[pairs.robot, 3:])
        self._vs_scene = np.flatnonzero(pairs.robot_vs_scene).astype(np.int64)
        self._self = np.ascontiguousarray(pairs.self_pairs)
        boxes = scene_boxes(model, data, pairs.scene)
        self._scene_lo, self._scene_hi = boxes[:, 0], boxes[:, 1]
        leaves = _leaves(boxes.mean(axis=1), np.arange(pairs.scene.size, dtype=np.int64))
        self._members = np.full((len(leaves), LEAF_SIZE), -1, dtype=np.int64)
        for k, leaf in enumerate(leaves):
            self._members[k, : leaf.size] = leaf
        self._leaf_lo = np.stack([self._scene_lo[leaf].min(axis=0) for leaf in leaves])
        self._leaf_hi = np.stack([self._scene_hi[leaf].max(axis=0) for leaf in leaves])
        size = int(self._vs_scene.size * pairs.scene.size + self._self.shape[0])
        self._g1 = np.empty(size, dtype=np.int64)
        self._g2 = np.empty(size, dtype=np.int64)
        self._bound = np.empty(size)

    @property
    def n_leaves(self) -> int:
        """Number of scene leaves."""
        return int(self._members.shape[0])

    def candidates(self, threshold: float) -> tuple[IntArray, IntArray, FloatArray]:
        """Pairs whose boxes are closer than ``threshold``, nearest first.

        Args:
            threshold: Distance of interest [m]; pairs whose boxes are farther apart are dropped
                (at ``threshold <= 0`` only pairs whose boxes overlap are kept).

        Returns:
            Geom ids of the robot side (n,), of the other side (n,), and the lower bound of each
            pair's distance (n,) [m] (the distance between their boxes), sorted ascending.
        """
        d = self._data
        n = _shortlist(
            d.geom_xpos,
            d.geom_xmat,
            self._robot,
            self._c_G,
            self._h_G,
            self._vs_scene,
            self._leaf_lo,
            self._leaf_hi,
            self._members,
            self._scene,
            self._scene_lo,
            self._scene_hi,
            self._self,
            max(float(threshold), 0.0),
            self._g1,
            self._g2,
            self._bound,
        )
        return self._g1[:n], self._g2[:n], self._bound[:n]


@compiled
def _gap2(lo1: FloatArray, hi1: FloatArray, lo2: FloatArray, hi2: FloatArray) -> float:
    """Squared distance between two boxes [m^2] (0 when they overlap)."""
    total = 0.0
    for i in range(3):
        gap = max(lo2[i] - hi1[i], lo1[i] - hi2[i], 0.0)
        total += gap * gap
    return total


@compiled
def _shortlist(
    xpos: FloatArray,
    xmat: FloatArray,
    robot: IntArray,
    c_G: FloatArray,
    h_G: FloatArray,
    vs_scene: IntArray,
    leaf_lo: FloatArray,
    leaf_hi: FloatArray,
    members: IntArray,
    scene: IntArray,
    scene_lo: FloatArray,
    scene_hi: FloatArray,
    self_pairs: IntArray,
    threshold: float,
    g1: IntArray,
    g2: IntArray,
    bound: FloatArray,
) -> int:
    """Write the candidate pairs, nearest first, into g1, g2, bound; return their number."""
    n_r = robot.size
    lo = np.empty((n_r, 3))
    hi = np.empty((n_r, 3))
    for k in range(n_r):
        g = robot[k]
        for i in range(3):
            c, h = xpos[g, i], 0.0
            for j in range(3):
                r = xmat[g, 3 * i + j]
                c += r * c_G[k, j]
                h += abs(r) * h_G[k, j]
            lo[k, i], hi[k, i] = c - h, c + h
    t2 = threshold * threshold
    n = 0
    for k in vs_scene:
        for leaf in range(leaf_lo.shape[0]):
            if _gap2(lo[k], hi[k], leaf_lo[leaf], leaf_hi[leaf]) > t2:
                continue
            for s in members[leaf]:
                if s < 0:
                    break
                gap2 = _gap2(lo[k], hi[k], scene_lo[s], scene_hi[s])
                if gap2 <= t2:
                    g1[n], g2[n], bound[n] = robot[k], scene[s], np.sqrt(gap2)
                    n += 1
    for p in range(self_pairs.shape[0]):
        a, b = self_pairs[p, 0], self_pairs[p, 1]
        gap2 = _gap2(lo[a], hi[a], lo[b], hi[b])
        if gap2 <= t2:
            g1[n], g2[n], bound[n] = robot[a], robot[b], np.sqrt(gap2)
            n += 1
    order = np.argsort(bound[:n], kind="mergesort")
    g1[:n], g2[:n], bound[:n] = g1[:n][order], g2[:n][order], bound[:n][order]
    return n
