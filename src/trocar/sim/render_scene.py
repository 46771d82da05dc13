"""The scene model a video draws: the static boxes merged into meshes (:func:`video_scene`).

The phantom is 499 boxes welded to the world, one colour. Drawn one by one, each box is a draw
call of its own; merged into one mesh (per body, material, colour and group) they are one. With
software OpenGL (Mesa llvmpipe) this took about 0.6 ms off a 640x360 frame of about 8 ms, and the
picture is the same (at most 1 of 255 in any pixel: every triangle keeps its own vertices, so the
box faces stay flat-shaded). The model is for drawing only: the merged mesh collides with nothing
and weighs nothing, and the joints, bodies and sites (so the posing indices) are the scene's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from trocar.errors import ModelError
from trocar.geometry import meshes
from trocar.geometry.arrays import FloatArray
from trocar.geometry.so3 import matrix_from_quaternion
from trocar.robots import asset_path
from trocar.sim.scene import SceneModel

#: Fewest boxes of one body and look that are merged into a mesh.
MERGE_AT_LEAST = 8

_Key = tuple[int, int, tuple[float, ...], int]


def _static_boxes(m: mujoco.MjModel) -> dict[_Key, list[int]]:
    """The box geoms of bodies welded to the world, by (body, material, colour, group)."""
    groups: dict[_Key, list[int]] = {}
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        if int(m.body_weldid[body]) != 0 or int(m.geom_type[g]) != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        key = (body, int(m.geom_matid[g]), tuple(float(v) for v in m.geom_rgba[g]),
               int(m.geom_group[g]))  # fmt: skip
        groups.setdefault(key, []).append(g)
    return {k: gs for k, gs in groups.items() if len(gs) >= MERGE_AT_LEAST}


def _box_triangles(m: mujoco.MjModel, geoms: list[int]) -> FloatArray:
    """The triangles (n, 3, 3) [m] of box geoms in their body's frame, none sharing vertices."""
    parts = []
    for g in geoms:
        v, f = meshes.box(m.geom_size[g])
        v = v @ matrix_from_quaternion(m.geom_quat[g]).T + m.geom_pos[g]
        parts.append(v[f])
    return np.concatenate(parts)


def merged_model() -> mujoco.MjModel:
    """The scene's model with each body's static boxes of one look merged into one mesh geom.

    Raises:
        ModelError: The merged model does not compile (or geoms to merge have no names).
    """
    path = str(asset_path("scene"))
    m = mujoco.MjModel.from_xml_path(path)
    spec = mujoco.MjSpec.from_file(path)
    for (body, mat, rgba, group), geoms in _static_boxes(m).items():
        names = [m.geom(g).name for g in geoms]
        if not all(names):
            raise ModelError(f"the boxes of body {m.body(body).name!r} to merge need names")
        triangles = _box_triangles(m, geoms)
        for name in names:
            spec.delete(spec.geom(name))
        mesh = spec.add_mesh(name=f"{m.body(body).name}_merged_boxes")
        mesh.uservert = triangles.reshape(-1).tolist()
        mesh.userface = np.arange(3 * len(triangles)).tolist()
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        geom = spec.body(m.body(body).name).add_geom(
            type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name, contype=0, conaffinity=0,
            group=group, rgba=list(rgba), mass=0.0,
        )  # fmt: skip
        if mat >= 0:
            geom.material = m.mat(mat).name
    try:
        return spec.compile()
    except ValueError as error:
        raise ModelError(f"the merged scene model does not compile: {error}") from error


def video_scene() -> SceneModel:
    """A :class:`SceneModel` whose model and data are :func:`merged_model`'s (drawing only)."""
    scene_model = SceneModel()
    m, merged = scene_model.model, merged_model()
    if (merged.nq, merged.nbody, merged.nsite, merged.ncam) != (m.nq, m.nbody, m.nsite, m.ncam):
        raise ModelError("merging the boxes changed the scene's joints, bodies, sites or cameras")
    scene_model.model, scene_model.data = merged, mujoco.MjData(merged)
    return scene_model


__all__ = ["MERGE_AT_LEAST", "merged_model", "video_scene"]
