"""Collision and clearance checker of the OR scene for free-space motion planning.

The checker owns its own MjModel/MjData of the scene (``trocar.robots.asset_path("scene")``),
never a physics :class:`~trocar.sim.world.World`'s. Its scene stands still: the instruments on
the table lie at the scene file's poses or at ``instrument_poses`` (for example a world's settled
ones), and the hand is frozen at ``hand_qpos`` (default open). A held instrument is moved, in the
checker's copy of the model only, from its free joint into the flange body ``iiwa_link_7`` at
``X_7E X_EI``, so that one ``mj_kinematics`` places it exactly where ``X_WB fk(q) X_EI`` says
(``X_7E`` is the ``flange`` site) and no per-query bookkeeping is needed.

Distances: ``clearance(q) = min over counted pairs (a, b) of d(a, b)``, capped at ``distmax``,
where ``d`` is MuJoCo's ``mj_geomDistance`` (the signed distance of two convex geoms by GJK,
the penetration depth by EPA when they overlap). Which pairs count is
:mod:`trocar.sim.collision_pairs`. The broad phase (:mod:`trocar.sim.broadphase`) shortlists the
pairs whose world boxes are closer than the distance of interest and gives each a lower bound of
its distance; the narrow phase visits them nearest first (branch and bound: it stops when the
next bound reaches the smallest distance found). ``is_valid`` shortlists at the requested
clearance only and returns at the first pair below it.

Why not ``mj_collision`` with geom margins (MuJoCo's own broad phase, reading ``contact.dist``):
measured on random box pairs within 50 mm, MuJoCo 4.0.1's box-box collider reported distances up
to 15 mm off (too small and too large) and missed 11 of 137 pairs inside the margin, while
``mj_geomDistance`` matched an independent convex minimisation to 1e-13 m; the phantom, the
table, the handles and the hand are all boxes. (Margins also add up per pair in 4.0.1: two geoms
with margin 0.06 m report a contact at 0.10 m.) Nor was it faster: 40 us at the scenario start
pose, where the contact filters let the hand's own parts in. Measured here (2 cores, median over
2000 uniform random joint vectors): ``is_valid(q, 0.01)`` 21 us on collision-free ones and 26 us
on colliding ones, ``clearance`` 27 us and 64 us; ``mj_kinematics`` of the 535-geom scene is
about 9 us of each. Deep penetrations into the phantom cost most (boxes that overlap give a
lower bound of 0 and cannot be pruned), up to a few hundred us for ``clearance``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import ModelError, ShapeError, TrocarError, UnknownNameError
from trocar.geometry.arrays import FloatArray, as_float_array
from trocar.geometry.se3 import make_pose
from trocar.geometry.so3 import matrix_from_quaternion, quaternion_from_matrix
from trocar.robots import asset_path, bh282, iiwa14, scene
from trocar.sim.broadphase import BroadPhase
from trocar.sim.collision_pairs import pair_sets

#: Default cap of the clearance [m].
DISTMAX = 0.05

#: How far outside its range a measured hand joint may be [rad] (it is clipped to the range).
HAND_RANGE_SLACK = 0.02


@dataclass(frozen=True, slots=True)
class Proximity:
    """The nearest counted pair of one configuration (world frame, SI units).

    Attributes:
        distance: Signed distance [m] (negative: penetration depth), ``distmax`` when nothing
            counted is within ``distmax``.
        geom1: The robot-side geom (arm, hand or held instrument), None when nothing is near.
        body1: Its body.
        geom2: The other geom (scene or robot), None when nothing is near.
        body2: Its body.
        point1: Nearest point on ``geom1`` (3,) [m], None when nothing is near.
        point2: Nearest point on ``geom2`` (3,) [m], None when nothing is near.
    """

    distance: float
    geom1: str | None = None
    body1: str | None = None
    geom2: str | None = None
    body2: str | None = None
    point1: FloatArray | None = None
    point2: FloatArray | None = None

    def __str__(self) -> str:
        """One line for error messages, e.g. ``iiwa_link_5 is 3.2 mm from phantom (...)``."""
        if self.geom1 is None:
            return f"nothing is within {self.distance * 1e3:.1f} mm"
        verb = "penetrates" if self.distance < 0 else "is"
        amount = f"{abs(self.distance) * 1e3:.1f} mm"
        where = "into" if self.distance < 0 else "from"
        return f"{self.body1} ({self.geom1}) {verb} {amount} {where} {self.body2} ({self.geom2})"


def _pose(X: npt.ArrayLike, name: str) -> FloatArray:
    """Validate a 4x4 rigid transform."""
    X_arr = as_float_array(X, name, trailing=(4, 4))
    if X_arr.shape != (4, 4):
        raise ShapeError(f"{name} must be one 4x4 pose, got shape {X_arr.shape}")
    R = X_arr[:3, :3]
    if not (
        np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        and np.linalg.det(R) > 0
        and np.allclose(X_arr[3], [0, 0, 0, 1])
    ):
        raise TrocarError(f"{name} must be a rigid transform (rotation, last row 0 0 0 1)")
    return X_arr


def _checker_model(held: str | None, X_EI: FloatArray | None) -> mujoco.MjModel:
    """The scene model, with the held instrument moved into the flange body at ``X_EI``."""
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    if held is not None and X_EI is not None:
        flange = spec.site(iiwa14.FLANGE_SITE)
        X_7I = make_pose(matrix_from_quaternion(flange.quat), flange.pos) @ X_EI
        body = spec.body(held)
        geoms = [(g.name, g.type, g.size.copy(), g.pos.copy(), g.quat.copy()) for g in body.geoms]
        sites = [(s.name, s.pos.copy(), s.quat.copy()) for s in body.sites]
        spec.delete(body)
        carried = flange.parent.add_body(
            name=held, pos=X_7I[:3, 3], quat=quaternion_from_matrix(X_7I[:3, :3])
        )
        for name, kind, size, pos, quat in geoms:
            carried.add_geom(name=name, type=kind, size=size, pos=pos, quat=quat)
        for name, pos, quat in sites:
            carried.add_site(name=name, pos=pos, quat=quat)
    try:
        return spec.compile()
    except ValueError as error:
        raise ModelError(f"the collision model does not compile: {error}") from error


class CollisionChecker:
    """Signed distances between the robot and the scene and between robot parts.

    Args:
        held: The instrument body held in the hand (``instrument_1`` .. ``instrument_4``), or None.
        X_EI: Pose of the held instrument's body frame in the flange frame E (4, 4) [m] (the
            tool-in-hand transform); required with ``held``, refused without it.
        instrument_poses: World poses X_WI (4, 4) [m] of instruments lying on the table, by name
            (default: the scene file's poses); an entry for the held instrument is ignored.
        hand_qpos: Hand joint positions (8,) [rad] in ``bh282.JOINT_NAMES`` order (default 0,
            the open hand), inside the joint ranges.
        distmax: Cap of the clearance [m], > 0: farther pairs are not measured.

    Raises:
        UnknownNameError: ``held`` or a key of ``instrument_poses`` is not an instrument.
        ShapeError: A pose or ``hand_qpos`` has the wrong shape or non-finite entries.
        TrocarError: ``X_EI`` given without ``held`` or missing with it, a pose that is not
            rigid, ``hand_qpos`` out of range, or ``distmax`` not > 0.
    """

    def __init__(
        self,
        *,
        held: str | None = None,
        X_EI: npt.ArrayLike | None = None,
        instrument_poses: Mapping[str, npt.ArrayLike] | None = None,
        hand_qpos: npt.ArrayLike | None = None,
        distmax: float = DISTMAX,
    ) -> None:
        """Build the checker's model, place the scene and prepare the broad phase."""
        allowed = ", ".join(scene.INSTRUMENT_NAMES)
        if held is not None and held not in scene.INSTRUMENT_NAMES:
            raise UnknownNameError(f"unknown held instrument {held!r}; allowed: {allowed}")
        if (held is None) != (X_EI is None):
            raise TrocarError("give X_EI (the held instrument in the flange frame) with held, only")
        if not (np.isfinite(distmax) and distmax > 0.0):
            raise TrocarError(f"distmax must be a finite distance > 0 [m], got {distmax}")
        self.distmax = float(distmax)
        self.held = held
        self.X_EI = None if X_EI is None else _pose(X_EI, "X_EI")
        self.model = _checker_model(held, self.X_EI)
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        self._arm = np.array([m.joint(n).qposadr[0] for n in iiwa14.JOINT_NAMES], dtype=np.int64)
        hand = np.array([m.joint(n).id for n in bh282.JOINT_NAMES], dtype=np.int64)
        q_hand = np.zeros(hand.size) if hand_qpos is None else np.asarray(hand_qpos, float)
        if q_hand.shape != (hand.size,) or not np.all(np.isfinite(q_hand)):
            raise ShapeError(f"hand_qpos must be {hand.size} finite joint positions [rad]")
        lo, hi = m.jnt_range[hand, 0], m.jnt_range[hand, 1]
        # Measured hand joints sit up to a few mrad outside their ranges (MuJoCo's limits are
        # soft): such values are taken at the limit.
        if np.any(q_hand < lo - HAND_RANGE_SLACK) or np.any(q_hand > hi + HAND_RANGE_SLACK):
            ranges = ", ".join(
                f"{n} [{a:.3f}, {b:.3f}]" for n, a, b in zip(bh282.JOINT_NAMES, lo, hi, strict=True)
            )
            raise TrocarError(
                f"hand_qpos must lie inside the joint ranges (to {HAND_RANGE_SLACK} rad) [rad]: "
                f"{ranges}"
            )
        q_hand = np.clip(q_hand, lo, hi)
        d.qpos[m.jnt_qposadr[hand]] = q_hand
        for name, X in (instrument_poses or {}).items():
            if name not in scene.INSTRUMENT_NAMES:
                raise UnknownNameError(f"unknown instrument {name!r}; allowed: {allowed}")
            if name == held:
                continue
            X_WI = _pose(X, f"instrument_poses[{name!r}]")
            adr = int(m.joint(f"{name}_joint").qposadr[0])
            d.qpos[adr : adr + 3] = X_WI[:3, 3]
            d.qpos[adr + 3 : adr + 7] = quaternion_from_matrix(X_WI[:3, :3])
        mujoco.mj_kinematics(m, d)
        self._broad = BroadPhase(m, d, pair_sets(m, held))
        self._fromto = np.empty(6)

    def _place(self, q: npt.ArrayLike) -> None:
        q_arr = np.asarray(q, dtype=np.float64)
        if q_arr.shape != (iiwa14.N_JOINTS,) or not np.all(np.isfinite(q_arr)):
            raise ShapeError(f"q must be {iiwa14.N_JOINTS} finite joint angles [rad], got {q!r}")
        self.data.qpos[self._arm] = q_arr
        mujoco.mj_kinematics(self.model, self.data)

    def clearance(self, q: npt.ArrayLike) -> float:
        """Smallest signed distance of the counted pairs at joints q (7,) [rad], capped [m].

        Returns:
            ``min(distmax, min_pairs d)``; negative when two counted geoms penetrate.
        """
        self._place(q)
        g1, g2, bound = self._broad.candidates(self.distmax)
        best = self.distmax
        m, d, distance = self.model, self.data, mujoco.mj_geomDistance
        for a, b, lower in zip(g1.tolist(), g2.tolist(), bound.tolist(), strict=True):
            if lower > 0.0 and lower >= best:
                break
            best = min(best, distance(m, d, a, b, max(best, 0.0), None))
        return float(best)

    def is_valid(self, q: npt.ArrayLike, clearance: float) -> bool:
        """Whether ``clearance(q) >= clearance`` [m], returning at the first pair nearer than it."""
        self._place(q)
        limit = float(clearance)
        if limit > self.distmax:
            raise TrocarError(f"clearance {limit} m exceeds the checker's distmax {self.distmax} m")
        g1, g2, _ = self._broad.candidates(limit)
        m, d, distance = self.model, self.data, mujoco.mj_geomDistance
        cap = max(limit, 0.0) + 1e-3
        return all(
            distance(m, d, a, b, cap, None) >= limit
            for a, b in zip(g1.tolist(), g2.tolist(), strict=True)
        )

    def closest(self, q: npt.ArrayLike) -> Proximity:
        """The nearest counted pair at joints q (7,) [rad] within ``distmax`` (for messages)."""
        self._place(q)
        g1, g2, bound = self._broad.candidates(self.distmax)
        best, pair = self.distmax, None
        m, d = self.model, self.data
        for a, b, lower in zip(g1.tolist(), g2.tolist(), bound.tolist(), strict=True):
            if lower > 0.0 and lower >= best:
                break
            value = mujoco.mj_geomDistance(m, d, a, b, max(best, 0.0), None)
            if value < best:
                best, pair = value, (a, b)
        if pair is None:
            return Proximity(distance=best)
        a, b = pair
        best = mujoco.mj_geomDistance(m, d, a, b, self.distmax, self._fromto)
        return Proximity(
            distance=float(best),
            geom1=m.geom(a).name,
            body1=m.body(m.geom_bodyid[a]).name,
            geom2=m.geom(b).name,
            body2=m.body(m.geom_bodyid[b]).name,
            point1=self._fromto[:3].copy(),
            point2=self._fromto[3:].copy(),
        )
