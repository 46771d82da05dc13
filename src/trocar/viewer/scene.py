"""The 3-D scene of a run in a viser server: the model's shapes posed from a state, and markers.

:class:`SceneView` adds every visible geom of the MJCF (one mesh per body and colour, under a
frame per body, :func:`~trocar.sim.posing.body_meshes`) and the markers of the RCM task: the
trocar point, the shaft line, the planned and the actual tip paths (thin tubes) and the
wall-force arrow.
:meth:`SceneView.show` poses the bodies from a :class:`ViewState` (a row of the log in a replay,
the latest sample in the live view); viser sends only what changed, batched per call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import viser

from trocar.geometry.arrays import FloatArray
from trocar.sim.posing import ScenePoser, body_meshes, fit_planes
from trocar.viewer.polyline import polyline, tube

#: Colours of the markers (RGB 0-255).
FULCRUM_RGB, SHAFT_RGB = (255, 200, 0), (255, 255, 255)
PLANNED_RGB, ACTUAL_RGB, FORCE_RGB = (0, 120, 255), (255, 40, 40), (255, 0, 200)
#: Length of the drawn shaft line behind the tip [m] and of 1 N of wall force [m].
SHAFT_LENGTH, FORCE_SCALE = 0.45, 0.05


@dataclass(frozen=True)
class ViewState:
    """What one moment of a run shows (world frame, SI units).

    Attributes:
        q: Arm joints (7,) [rad].
        hand_qpos: Finger joints (8,) [rad] (None: as last shown).
        instrument_qpos: Instruments' free-joint states (4, 7) (None: as last shown).
        tip: Instrument tip (3,) [m].
        axis: Unit shaft direction toward the tip (3,).
        wall_force: Wall force magnitude [N].
    """

    q: FloatArray
    hand_qpos: FloatArray | None
    instrument_qpos: FloatArray | None
    tip: FloatArray
    axis: FloatArray
    wall_force: float


def _rgb(rgba: FloatArray) -> tuple[int, int, int]:
    r, g, b = (round(255 * float(c)) for c in rgba[:3])
    return r, g, b


def z_to(axis: npt.ArrayLike) -> FloatArray:
    """The unit quaternion wxyz of the shortest rotation taking +z onto ``axis`` (3,)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    if a[2] < -1.0 + 1e-12:  # opposite: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([1.0 + a[2], -a[1], a[0], 0.0])  # (1 + z.a, z x a)
    return np.asarray(q / np.linalg.norm(q), dtype=np.float64)


class SceneView:
    """The scene of the model in ``server`` (see the module docstring).

    Args:
        server: The viser server.
        poser: The posed scene model (its data is overwritten by :meth:`show`).
        fulcrum: The true trocar point (3,) [m] (NaN: not drawn).
    """

    def __init__(self, server: viser.ViserServer, poser: ScenePoser, fulcrum: FloatArray) -> None:
        """Add the bodies, their meshes and the markers."""
        self.server, self.poser = server, poser
        self.fulcrum = np.asarray(fulcrum, dtype=np.float64)
        scene = server.scene
        scene.set_up_direction("+z")
        fit_planes(poser.model, poser.data)
        self.frames: dict[int, viser.FrameHandle] = {}
        for k, shape in enumerate(body_meshes(poser.model)):
            if shape.body_id not in self.frames:
                self.frames[shape.body_id] = scene.add_frame(
                    f"/model/{shape.body}", show_axes=False
                )
            scene.add_mesh_simple(
                f"/model/{shape.body}/mesh{k}",
                shape.vertices.astype(np.float32),
                shape.faces.astype(np.uint32),
                color=_rgb(shape.rgba),
                opacity=float(shape.rgba[3]) if shape.rgba[3] < 1.0 else None,
                flat_shading=True,
                cast_shadow=False,
                receive_shadow=False,
            )
        if np.isfinite(self.fulcrum).all():
            scene.add_icosphere(
                "/markers/fulcrum", radius=0.006, color=FULCRUM_RGB, position=tuple(self.fulcrum)
            )
        # The shaft line is drawn once along the z axis of a frame posed at the tip: a pose per
        # frame instead of a new line geometry for the browser to build and upload.
        self.shaft = scene.add_frame("/markers/shaft", show_axes=False, visible=False)
        scene.add_line_segments(
            "/markers/shaft/line", np.array([[[0.0, 0.0, -SHAFT_LENGTH], [0.0, 0.0, 0.0]]]),
            SHAFT_RGB, thickness=3.0, thickness_units="screen",
        )  # fmt: skip
        self.force = scene.add_arrows(
            "/markers/wall_force", np.zeros((1, 2, 3)), FORCE_RGB, shaft_radius=0.002,
            head_radius=0.005, head_length=0.01, visible=False,
        )  # fmt: skip
        self._sent = np.full((poser.model.nbody, 7), np.nan)
        self.planned: viser.MeshHandle | None = None
        self.actual: viser.MeshHandle | None = None

    def set_paths(self, planned: npt.ArrayLike, actual: npt.ArrayLike) -> None:
        """Draw the planned and the actual tip paths (points (n, 3) [m]; NaN rows skipped).

        Each is simplified (:func:`~trocar.viewer.polyline.polyline`) and drawn as one mesh of
        thin prisms (:func:`~trocar.viewer.polyline.tube`).
        """
        for name, points, rgb in (
            ("planned", planned, PLANNED_RGB),
            ("actual", actual, ACTUAL_RGB),
        ):
            segments = polyline(points)
            if len(segments):  # one mesh, not a line per segment (see polyline)
                vertices, faces = tube(segments)
                handle = self.server.scene.add_mesh_simple(
                    f"/markers/{name}_tip_path", vertices.astype(np.float32),
                    faces.astype(np.uint32), color=rgb, flat_shading=True, cast_shadow=False,
                    receive_shadow=False,
                )  # fmt: skip
                setattr(self, name, handle)

    def show(self, state: ViewState) -> None:
        """Pose every body and marker from ``state``."""
        self.poser.set(state.q, state.hand_qpos, state.instrument_qpos)
        xpos, xquat = self.poser.body_poses()
        pose = np.hstack([xpos, xquat])
        # Only the bodies that moved are sent (the room, the tables and the resting instruments
        # keep still): one vectorised comparison instead of viser's per-handle checks.
        moved = ~np.all(np.abs(pose - self._sent) <= 1e-9, axis=1)  # NaN: never sent
        with self.server.atomic():
            for body, frame in self.frames.items():
                if moved[body]:
                    frame.position = xpos[body]
                    frame.wxyz = xquat[body]
            self._sent = pose
            tip, axis = np.asarray(state.tip), np.asarray(state.axis)
            if np.isfinite(tip).all() and np.isfinite(axis).all():
                self.shaft.position = tip
                self.shaft.wxyz = z_to(axis)
                if not self.shaft.visible:
                    self.shaft.visible = True
            self._show_force(tip, axis, state.wall_force)

    def _show_force(self, tip: FloatArray, axis: FloatArray, force: float) -> None:
        # The wall pushes the shaft toward the trocar point, where the shaft crosses the wall.
        if not (np.isfinite(force) and force > 1e-6 and np.isfinite(self.fulcrum).all()):
            self.force.visible = False
            return
        closest = tip + axis * float((self.fulcrum - tip) @ axis)
        toward = self.fulcrum - closest
        norm = float(np.linalg.norm(toward))
        direction = toward / norm if norm > 0.0 else np.cross(axis, [0.0, 0.0, 1.0])
        end = self.fulcrum + FORCE_SCALE * force * direction
        self.force.points = np.array([[self.fulcrum, end]])
        self.force.visible = True


__all__ = ["SHAFT_LENGTH", "SceneView", "ViewState", "polyline", "z_to"]
