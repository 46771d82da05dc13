"""The abdominal wall acting on a simulated instrument (the paper), in MuJoCo.

The wall is a linear spring in the wall plane (through the fulcrum ``O_F``, normal ``z_F``): where
the shaft axis crosses that plane, at ``c``, it pushes the shaft back toward the fulcrum with

    f = lambda (O_F - c),   |f| = lambda e_s,   e_s = |O_F - c|,

the geometry of :func:`trocar.rcm.metrics.wall_contact` (reused here, not re-derived). Exactly,
``e_rcm = e_s sin(angle of O_F - c to the shaft)``; the paper's ``e_s = e_rcm / cos(gamma)`` (gamma:
angle of the error to the wall) is exact when the offset lies in the plane of the tilt. The force
acts at ``c``, so about the instrument's centre of mass ``p_com`` it carries the torque
``(c - p_com) x f``; :func:`mujoco.mj_applyFT` maps that wrench onto the generalised force of the
instrument's free joint.

The wall only acts while the shaft really passes through it: the crossing must lie on the shaft,
between the handle (the ``instrument_<k>_axis`` site, where the shaft leaves the handle) and the
tip (the ``instrument_<k>_tip`` site), and within ``capture_radius`` of the fulcrum (a crossing
farther out is not in this port). Otherwise the force is zero.

Ownership: :meth:`AbdominalWall.apply` *writes* (does not add to) the entries of
``data.qfrc_applied`` that belong to the instrument's free joint; other forces on the instrument
should go through ``data.xfrc_applied``. The force is held for the control period (all its physics
substeps), like the arm torques of :class:`~trocar.sim.world.World`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError, UnknownNameError
from trocar.geometry import single
from trocar.geometry.arrays import FloatArray, as_float_array

#: Default wall elasticity lambda [N/m] (the scenario's default).
DEFAULT_STIFFNESS = 500.0
#: Default largest wall offset e_s at which the shaft counts as being in the port [m].
DEFAULT_CAPTURE_RADIUS = 0.03


@dataclass(frozen=True, slots=True)
class WallForce:
    """What the wall did in one control tick (for logging).

    Attributes:
        active: Whether the shaft passes the wall within the capture radius (force applied).
        crossing: Where the shaft axis crosses the wall plane (3,) [m] in W; NaN if parallel.
        e_s: Distance of the crossing from the fulcrum [m]; NaN if the shaft is parallel.
        depth: Position of the crossing along the shaft from the handle end of the shaft
            (the axis site) toward the tip [m]; NaN if parallel.
        force: Force applied to the instrument at the crossing (3,) [N] in W; zero if inactive.
        torque: Its torque about the instrument's centre of mass (3,) [N m] in W.
    """

    active: bool
    crossing: FloatArray
    e_s: float
    depth: float
    force: FloatArray
    torque: FloatArray

    @property
    def magnitude(self) -> float:
        """``|f|`` [N] (``lambda e_s`` while active, else 0)."""
        return single.norm(self.force)


class AbdominalWall:
    """The elastic wall of one port acting on one free instrument body.

    Args:
        model: The compiled scene (it must hold the instrument body, with a free joint and the
            sites ``<instrument>_axis`` and ``<instrument>_tip``).
        instrument: Instrument body name, e.g. ``"instrument_1"``.
        X_WF: Port (fulcrum) pose in the world (4, 4); its z axis is the wall normal.
        stiffness: Wall elasticity lambda [N/m], finite and >= 0 (scenario ``wall.stiffness``).
        capture_radius: Largest ``e_s`` [m] at which the shaft counts as being in the port.

    Raises:
        UnknownNameError: ``instrument`` is not a free body with both sites; lists the valid ones.
        TrocarError: ``stiffness`` or ``capture_radius`` is negative or not finite.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        instrument: str,
        X_WF: npt.ArrayLike,
        stiffness: float = DEFAULT_STIFFNESS,
        capture_radius: float = DEFAULT_CAPTURE_RADIUS,
    ) -> None:
        """Resolve the instrument's body, joint and sites and validate the parameters."""
        allowed = _instruments(model)
        if instrument not in allowed:
            raise UnknownNameError(
                f"unknown instrument {instrument!r}; allowed: {', '.join(allowed) or 'none'}"
            )
        for name, value in (("stiffness", stiffness), ("capture_radius", capture_radius)):
            if not (np.isfinite(value) and value >= 0.0):
                raise TrocarError(f"wall {name} must be a finite value >= 0, got {value}")
        X = as_float_array(X_WF, "X_WF", trailing=(4, 4)).reshape(4, 4)
        self.model = model
        self.instrument = instrument
        self.O_F = np.array(X[:3, 3])
        self.z_F = np.array(X[:3, 2])
        self.stiffness = float(stiffness)
        self.capture_radius = float(capture_radius)
        body = model.body(instrument)
        self._body = int(body.id)
        dof = int(model.jnt_dofadr[body.jntadr[0]])
        self._dofs = slice(dof, dof + 6)
        self._axis = int(model.site(f"{instrument}_axis").id)
        self._tip = int(model.site(f"{instrument}_tip").id)
        self._qfrc = np.zeros(model.nv)
        self._n = self.z_F / single.norm_last(self.z_F)
        self._zero3 = np.zeros(3)
        self._data: mujoco.MjData | None = None
        self._site_xpos = self._site_xmat = self._xipos = self._qfrc_applied = self._zero3

    def apply(self, data: mujoco.MjData, *, refresh: bool = True) -> WallForce:
        """Compute the wall force for the current state and apply it for the next steps.

        Refreshes the position-dependent quantities (``mj_kinematics``, ``mj_comPos``) so the
        force acts at the crossing of the *current* shaft (after ``mj_step`` they date from the
        start of the last step); the next ``mj_step`` recomputes them anyway.

        Args:
            data: The simulation data of :attr:`model`; its ``qfrc_applied`` entries of the
                instrument's free joint are overwritten.
            refresh: False where the caller has just computed the position stage of the
                current state (``mj_step1``), which the refresh would repeat bit for bit.

        Returns:
            The applied force, its point and torque, and ``e_s``.
        """
        active, crossing, e_s, depth, force = self._apply(data, refresh)
        torque = single.cross(crossing - self._xipos[self._body], force) if active else np.zeros(3)
        return WallForce(
            active=active, crossing=crossing, e_s=e_s, depth=depth, force=force, torque=torque
        )

    def apply_force(
        self, data: mujoco.MjData, *, refresh: bool = True
    ) -> tuple[bool, FloatArray, float]:
        """:meth:`apply` for the tick loop: only whether it acts, the force (3,) [N] and ``|f|``.

        The same force as :meth:`apply` (bit for bit), without the parts only a log of the
        wall's geometry needs (the torque, the crossing's depth).
        """
        active, _, _, _, force = self._apply(data, refresh)
        return active, force, single.norm(force) if active else 0.0

    def _apply(
        self, data: mujoco.MjData, refresh: bool
    ) -> tuple[bool, FloatArray, float, float, FloatArray]:
        """Apply the force; (active, crossing, e_s, depth, force) as :class:`WallForce` has them."""
        m = self.model
        if refresh:
            mujoco.mj_kinematics(m, data)
            mujoco.mj_comPos(m, data)
        if self._data is not data:  # numpy views of its arrays, made once per MjData
            self._data = data
            self._site_xpos, self._site_xmat = data.site_xpos, data.site_xmat
            self._xipos, self._qfrc_applied = data.xipos, data.qfrc_applied
        # The arithmetic of trocar.rcm.metrics.wall_contact on one shaft, operation for operation
        # (a test checks both give the same bits), without its validation and broadcasting: the
        # element-wise steps on Python floats (the same IEEE operations as numpy's), the two dot
        # products that reach the force with numpy's einsum, as there.
        p0, p1, p2 = self._site_xpos[self._axis].tolist()
        _, _, r0, _, _, r1, _, _, r2 = self._site_xmat[self._axis].tolist()
        length = single.norm3(r0, r1, r2)
        x = np.array((r0 / length, r1 / length, r2 / length))
        along = float(np.einsum("...i,...i->...", x, self._n))
        if abs(along) > 1e-12:
            o0, o1, o2 = self.O_F.tolist()
            t = float(np.einsum("...i,...i->...", self.O_F - (p0, p1, p2), self._n)) / along
            x0, x1, x2 = x.tolist()
            c0, c1, c2 = p0 + t * x0, p1 + t * x1, p2 + t * x2
            d0, d1, d2 = o0 - c0, o1 - c1, o2 - c2
            e_s = single.norm3(d0, d1, d2)
            # Where the crossing lies along the shaft, and the shaft's length (projections on
            # the unnormalised axis): only compared with each other.
            t0, t1, t2 = self._site_xpos[self._tip].tolist()
            shaft = ((t0 - p0) * r0 + (t1 - p1) * r1) + (t2 - p2) * r2
            depth = ((c0 - p0) * r0 + (c1 - p1) * r1) + (c2 - p2) * r2
            finite = math.isfinite(c0) and math.isfinite(c1) and math.isfinite(c2)
            active = finite and 0.0 <= depth <= shaft and e_s <= self.capture_radius
            crossing = np.array((c0, c1, c2))
        else:
            crossing = np.full(3, np.nan)
            e_s = depth = math.nan
            active = False
        dofs = self._dofs
        if not active:
            self._qfrc_applied[dofs] = 0.0
            return False, crossing, e_s, depth, np.zeros(3)
        k = self.stiffness
        force = np.array((k * d0, k * d1, k * d2))
        qfrc = self._qfrc
        qfrc[:] = 0.0
        mujoco.mj_applyFT(m, data, force, self._zero3, crossing, self._body, qfrc)
        self._qfrc_applied[dofs] = qfrc[dofs]
        return True, crossing, e_s, depth, force

    def release(self, data: mujoco.MjData) -> None:
        """Remove the wall force from ``data`` (zero the instrument's ``qfrc_applied``)."""
        data.qfrc_applied[self._dofs] = 0.0


def _instruments(model: mujoco.MjModel) -> list[str]:
    """Names of the free bodies that carry both an ``_axis`` and a ``_tip`` site."""
    sites = {model.site(i).name for i in range(model.nsite)}
    names = []
    for b in range(model.nbody):
        body = model.body(b)
        if body.jntnum[0] != 1 or model.jnt_type[body.jntadr[0]] != mujoco.mjtJoint.mjJNT_FREE:
            continue
        if f"{body.name}_axis" in sites and f"{body.name}_tip" in sites:
            names.append(body.name)
    return names
