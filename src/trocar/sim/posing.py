"""The scene posed from a logged state, and its shapes as coloured triangle meshes.

A replay (the web viewer, the video) needs two things from the model, and this module is where it
gets them without importing MuJoCo itself:

* :func:`body_meshes`: every visible geom of the MJCF (boxes, cylinders, capsules, spheres,
  planes, meshes) as triangles in its body's frame, merged per body and colour;
* :class:`ScenePoser`: the scene's kinematics set from what the time series logs (arm joints,
  finger joints, the instruments' free-body states), giving every body's world pose and an
  ``MjData`` a :class:`~trocar.sim.render.Renderer` draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import ShapeError
from trocar.geometry import meshes
from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import matrix_from_quaternion
from trocar.robots import bh282, scene
from trocar.sim.scene import SceneModel

#: Geom groups MuJoCo's viewer shows by default (higher groups hold collision-only shapes).
VISIBLE_GROUPS = (0, 1, 2)
#: Half-size of a plane of size 0 (an infinite ground plane) as drawn [m].
PLANE_HALF = 3.0
#: Side of the quads a video's renderer draws a plane in [m] (MuJoCo's grid for spot lights).
PLANE_QUAD = 1.0
#: How far the web viewer's floor reaches beyond the scene above it [m] (:func:`fit_planes`).
FLOOR_MARGIN = 0.5


@dataclass(frozen=True)
class BodyMesh:
    """The geoms of one body that share a colour, as one triangle mesh in the body's frame.

    Attributes:
        body: Body name.
        body_id: Body index in the model.
        rgba: Colour (4,) in [0, 1].
        vertices: Vertices (n, 3) [m] in the body frame.
        faces: Triangles (m, 3) int32.
    """

    body: str
    body_id: int
    rgba: FloatArray
    vertices: FloatArray
    faces: npt.NDArray[np.int32]


def _geom_triangles(m: mujoco.MjModel, g: int) -> tuple[FloatArray, npt.NDArray[np.int32]] | None:
    """Triangles of geom ``g`` in its own frame, or None for a type not drawn (height fields)."""
    kind, size = int(m.geom_type[g]), np.asarray(m.geom_size[g], dtype=np.float64)
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_BOX:
        return meshes.box(size)
    if kind == T.mjGEOM_CYLINDER:
        return meshes.cylinder(size[0], size[1])
    if kind == T.mjGEOM_CAPSULE:
        return meshes.capsule(size[0], size[1])
    if kind in (T.mjGEOM_SPHERE, T.mjGEOM_ELLIPSOID):
        v, f = meshes.sphere(1.0)
        return v * (size if kind == T.mjGEOM_ELLIPSOID else size[0]), f
    if kind == T.mjGEOM_PLANE:
        return meshes.plane(size[0] or PLANE_HALF, size[1] or PLANE_HALF)
    if kind == T.mjGEOM_MESH:
        mesh = int(m.geom_dataid[g])
        a, n = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
        fa, fn = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
        v = np.asarray(m.mesh_vert[a : a + n], dtype=np.float64)
        return v, np.asarray(m.mesh_face[fa : fa + fn], dtype=np.int32)
    return None


def geom_rgba(m: mujoco.MjModel, g: int) -> FloatArray:
    """The colour a geom is drawn with: its material's, when it has one, else its own."""
    mat = int(m.geom_matid[g])
    return np.array(m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g], dtype=np.float64)


def body_meshes(model: mujoco.MjModel) -> tuple[BodyMesh, ...]:
    """Every visible geom of ``model`` as meshes in its body's frame, one per (body, colour).

    Geoms outside :data:`VISIBLE_GROUPS` or fully transparent are left out.
    """
    groups: dict[tuple[int, tuple[float, ...]], list[tuple[FloatArray, npt.NDArray[np.int32]]]] = {}
    for g in range(model.ngeom):
        rgba = geom_rgba(model, g)
        if int(model.geom_group[g]) not in VISIBLE_GROUPS or rgba[3] <= 0.0:
            continue
        shape = _geom_triangles(model, g)
        if shape is None:
            continue
        X = np.eye(4)
        X[:3, :3] = matrix_from_quaternion(model.geom_quat[g])
        X[:3, 3] = model.geom_pos[g]
        key = (int(model.geom_bodyid[g]), tuple(np.round(rgba, 4)))
        groups.setdefault(key, []).append((meshes.transformed(shape[0], X), shape[1]))
    out = []
    for (body, colour), parts in groups.items():
        offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
        out.append(
            BodyMesh(
                body=model.body(body).name,
                body_id=body,
                rgba=np.array(colour),
                vertices=np.vstack([v for v, _ in parts]),
                faces=np.vstack([f + o for (_, f), o in zip(parts, offsets, strict=True)]),
            )
        )
    return tuple(out)


def cheap_rendering(model: mujoco.MjModel, floor_half: float = PLANE_HALF) -> None:
    """Make offscreen rendering of a posing model cheap (a video's model; never physics).

    Measured with software OpenGL (Mesa llvmpipe) at 640x360, per frame: 4x multisampling cost
    about 20 ms; MuJoCo's 4 x 4 quads per box face about 8 ms for the phantom's 524 boxes; the
    infinite, textured floor plane about 4 ms (its grid reaches the far clipping plane); the
    floor's 5 cm lighting grid (14 400 quads over 6 m x 6 m) about 4 ms more. So: no
    multisampling, one quad per face, infinite planes cut to ``floor_half`` [m] (as the web
    viewer draws them, :data:`PLANE_HALF`) and drawn in quads of :data:`PLANE_QUAD` (the
    picture changed by at most 1 of 255 in any pixel: the lights are directional). Call before
    creating the renderer.
    """
    model.vis.quality.offsamples = 0
    model.vis.quality.numquads = 1
    for g in range(model.ngeom):
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE:
            size = model.geom_size[g]
            size[:2] = [s or floor_half for s in size[:2]]
            size[2] = max(float(size[2]), PLANE_QUAD)


def fit_planes(model: mujoco.MjModel, data: mujoco.MjData, margin: float = FLOOR_MARGIN) -> None:
    """Cut a posing model's infinite planes to the scene above them, plus ``margin`` [m].

    An infinite plane (size 0, the floor) becomes the rectangle under every other visible geom
    as posed in ``data`` (their bounding boxes), widened by ``margin`` on each side. What a
    browser draws costs it by the pixels covered (software WebGL, no GPU): the 6 m x 6 m floor
    covered half of the viewer's overview. Posing models only (a viewer's or a video's), never
    physics; call after the kinematics of ``data``.
    """
    planes = [
        g
        for g in range(model.ngeom)
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE
        and not (model.geom_size[g][0] and model.geom_size[g][1])
    ]
    shown = [
        g
        for g in range(model.ngeom)
        if g not in planes
        and int(model.geom_group[g]) in VISIBLE_GROUPS
        and geom_rgba(model, g)[3] > 0.0
    ]
    if not planes or not shown:
        return
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    box = np.asarray(model.geom_aabb[shown], dtype=np.float64)  # centre, half-size (geom frame)
    local = box[:, None, :3] + signs[None] * box[:, None, 3:]
    R = np.asarray(data.geom_xmat[shown], dtype=np.float64).reshape(-1, 3, 3)
    world = np.einsum("gij,gkj->gki", R, local) + np.asarray(data.geom_xpos[shown])[:, None]
    corners = world.reshape(-1, 3)
    for g in planes:
        Rg = np.asarray(data.geom_xmat[g], dtype=np.float64).reshape(3, 3)
        inplane = (corners - data.geom_xpos[g]) @ Rg  # in the plane's frame
        lo, hi = inplane[:, :2].min(axis=0) - margin, inplane[:, :2].max(axis=0) + margin
        centre = np.array([*(lo + hi) / 2.0, 0.0])
        model.geom_pos[g] += matrix_from_quaternion(model.geom_quat[g]) @ centre
        model.geom_size[g][:2] = (hi - lo) / 2.0


class ScenePoser:
    """The scene's kinematics set from logged joint and free-body states (no dynamics).

    Args:
        scene: The scene model to pose (its ``data`` is overwritten); default a new one.
    """

    def __init__(self, scene_model: SceneModel | None = None) -> None:
        """Resolve the joint addresses of the arm, the fingers and the instruments."""
        self.scene = scene_model or SceneModel()
        m = self.scene.model
        self.model = m
        self.data = self.scene.data
        self._hand = np.array([m.joint(n).qposadr[0] for n in bh282.JOINT_NAMES])
        self._instruments = np.concatenate(
            [
                np.arange(a, a + 7)
                for a in (int(m.jnt_qposadr[m.body(n).jntadr[0]]) for n in scene.INSTRUMENT_NAMES)
            ]
        )
        mujoco.mj_kinematics(m, self.data)
        mujoco.mj_camlight(m, self.data)

    def set(
        self,
        q: npt.ArrayLike,
        hand_qpos: npt.ArrayLike | None = None,
        instrument_qpos: npt.ArrayLike | None = None,
    ) -> None:
        """Pose the scene from logged joint and free-body states.

        Args:
            q: Arm joints (7,) [rad].
            hand_qpos: Finger joints (8,) [rad]; None keeps what was set last.
            instrument_qpos: The instruments' free-joint states (4, 7) (position [m], quaternion
                wxyz); None keeps what was set last.

        Raises:
            ShapeError: A value of the wrong size.
        """
        d = self.data
        for name, value, index in (
            ("q", q, self.scene.arm_qpos),
            ("hand_qpos", hand_qpos, self._hand),
            ("instrument_qpos", instrument_qpos, self._instruments),
        ):
            if value is None:
                continue
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            if v.shape != index.shape:
                raise ShapeError(f"{name} must have {index.size} values, got {v.size}")
            d.qpos[index] = v
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)  # the cameras and lights move with their bodies

    def body_poses(self) -> tuple[FloatArray, FloatArray]:
        """World positions (nbody, 3) [m] and quaternions wxyz (nbody, 4) of every body."""
        return np.array(self.data.xpos), np.array(self.data.xquat)

    def geom_poses(self) -> tuple[FloatArray, FloatArray]:
        """World positions (ngeom, 3) [m] and rotations (ngeom, 3, 3) of every geom."""
        return np.array(self.data.geom_xpos), np.array(self.data.geom_xmat).reshape(-1, 3, 3)

    def camera_view(self, name: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        """A named camera's world position [m], view direction and up direction (unit vectors)."""
        cam = self.data.camera(name)
        R = np.asarray(cam.xmat).reshape(3, 3)
        return np.array(cam.xpos), -R[:, 2].copy(), R[:, 1].copy()

    @property
    def site_names(self) -> tuple[str, ...]:
        """Names of the model's sites."""
        return tuple(self.model.site(i).name for i in range(self.model.nsite))

    def site(self, name: str) -> FloatArray:
        """World position (3,) [m] of a site in the current pose."""
        return np.array(self.data.site(name).xpos)


__all__ = [
    "FLOOR_MARGIN",
    "PLANE_HALF",
    "PLANE_QUAD",
    "VISIBLE_GROUPS",
    "BodyMesh",
    "ScenePoser",
    "body_meshes",
    "cheap_rendering",
    "fit_planes",
    "geom_rgba",
]
