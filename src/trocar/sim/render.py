"""Offscreen rendering of the scene: colour, depth and segmentation images with their cameras.

One :class:`Renderer` owns one MuJoCo offscreen context of a fixed size and renders any camera of
the model (by name) or a free look-at view (:class:`LookAt`). Shadows and reflections are off by
default: they cost 4-8x the time and carry nothing perception needs.

Every image comes with a :class:`CameraModel`: the pinhole intrinsics from MuJoCo's vertical field
of view and the image size, and the camera's pose ``X_WC`` in the world in the OpenCV convention
(x right, y down, z forward; MuJoCo's cameras look along their -z with y up). Pixel coordinates
follow OpenCV too: the centre of the top-left pixel is (0, 0), so the principal point of an image
``width`` x ``height`` is ((width - 1) / 2, (height - 1) / 2).

Depth and segmentation images are ground truth for tests and metrics; a perception pipeline takes
colour images and camera models only.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import TracebackType

import mujoco
import numpy as np
import numpy.typing as npt

from trocar.errors import TrocarError, UnknownNameError
from trocar.geometry.arrays import FloatArray

#: MuJoCo camera axes to OpenCV camera axes (flip y and z).
_MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraModel:
    """A calibrated pinhole camera at one instant.

    Attributes:
        name: The model's camera name, or ``"free"`` for a look-at view.
        width: Image width [px].
        height: Image height [px].
        fovy_deg: Vertical field of view [deg].
        K: Intrinsic matrix (3, 3) [px].
        X_WC: Camera pose in the world (4, 4) [m], OpenCV axes (z along the view).
    """

    name: str
    width: int
    height: int
    fovy_deg: float
    K: FloatArray
    X_WC: FloatArray

    @property
    def focal_px(self) -> float:
        """Focal length [px] (square pixels)."""
        return float(self.K[0, 0])

    def project(self, points_W: npt.ArrayLike) -> FloatArray:
        """Pixel coordinates (N, 2) of world points (N, 3) [m]; points behind the camera are NaN."""
        P = np.atleast_2d(np.asarray(points_W, dtype=float))
        R, p = self.X_WC[:3, :3], self.X_WC[:3, 3]
        P_C = (P - p) @ R
        uv = np.full((len(P), 2), np.nan)
        ahead = P_C[:, 2] > 0.0
        uvw = P_C[ahead] @ self.K.T
        uv[ahead] = uvw[:, :2] / uvw[:, 2:3]
        return uv

    def projection_matrix(self) -> FloatArray:
        """The 3x4 matrix ``K [R_CW | p_CW]`` that maps homogeneous world points to pixels."""
        R, p = self.X_WC[:3, :3], self.X_WC[:3, 3]
        return np.asarray(self.K @ np.hstack([R.T, (-R.T @ p)[:, None]]), dtype=float)


def intrinsics(width: int, height: int, fovy_deg: float) -> FloatArray:
    """Pinhole intrinsic matrix (3, 3) of MuJoCo's camera of vertical field of view ``fovy_deg``."""
    f = (height / 2.0) / np.tan(np.deg2rad(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class LookAt:
    """A free view: looks at ``target`` [m] from ``distance`` [m] at an azimuth and elevation [deg].

    Azimuth and elevation follow MuJoCo's free camera (elevation negative looks down).
    """

    target: tuple[float, float, float]
    distance: float
    azimuth_deg: float
    elevation_deg: float
    fovy_deg: float = 45.0


@dataclass(frozen=True)
class StereoPair:
    """Left and right colour images (H, W, 3) uint8 of the hand's stereo cameras, at one instant.

    Attributes:
        left: Left image.
        right: Right image.
        left_camera: Calibration and pose of the left camera.
        right_camera: Calibration and pose of the right camera.
        t: Simulated time of the images [s].
    """

    left: npt.NDArray[np.uint8]
    right: npt.NDArray[np.uint8]
    left_camera: CameraModel
    right_camera: CameraModel
    t: float

    @property
    def baseline(self) -> float:
        """Distance between the two camera centres [m]."""
        d = self.right_camera.X_WC[:3, 3] - self.left_camera.X_WC[:3, 3]
        return float(np.linalg.norm(d))


class Renderer:
    """Offscreen renderer of one model at a fixed image size.

    Args:
        model: The MuJoCo model (its offscreen buffer is enlarged if smaller than the image).
        width: Image width [px].
        height: Image height [px].
        shadows: Render shadows and reflections (slow; off for perception).
        sites: Draw the model's sites (markers such as the hand's grasp centre, which sits right
            in front of the stereo cameras; off for perception).

    Raises:
        TrocarError: The size is not positive, or no OpenGL platform can render (set
            ``MUJOCO_GL=egl`` or ``osmesa`` before trocar is imported).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 1280,
        height: int = 720,
        shadows: bool = False,
        sites: bool = False,
    ) -> None:
        """Create the offscreen context."""
        if width < 1 or height < 1:
            raise TrocarError(f"image size must be at least 1x1 px, got {width}x{height}")
        self.model = model
        self.width, self.height = int(width), int(height)
        glob = model.vis.global_
        glob.offwidth = max(int(glob.offwidth), self.width)
        glob.offheight = max(int(glob.offheight), self.height)
        try:
            self._renderer: mujoco.Renderer | None = mujoco.Renderer(
                model, height=self.height, width=self.width
            )
        except Exception as error:  # the GL platform is chosen by MUJOCO_GL at import
            raise TrocarError(
                f"offscreen rendering is unavailable ({error}); set MUJOCO_GL=egl, or install "
                "libosmesa6 and set MUJOCO_GL=osmesa, before importing trocar"
            ) from error
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = shadows
        self._option = mujoco.MjvOption()
        if not sites:
            self._option.sitegroup[:] = 0

    def __enter__(self) -> Renderer:
        """Use as a context manager that closes the context."""
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close the context."""
        self.close()

    def close(self) -> None:
        """Release the OpenGL context (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def _active(self) -> mujoco.Renderer:
        if self._renderer is None:
            raise TrocarError("the renderer is closed")
        return self._renderer

    def camera(self, data: mujoco.MjData, view: str | LookAt) -> CameraModel:
        """Calibration and world pose of a named camera, or of a free view, in ``data``'s state."""
        if isinstance(view, LookAt):
            return self._free_camera(view)
        try:
            cam = data.camera(view)
        except KeyError as error:
            names = [self.model.camera(i).name for i in range(self.model.ncam)]
            raise UnknownNameError(
                f"unknown camera {view!r}; allowed: {', '.join(names)}"
            ) from error
        fovy = float(self.model.cam_fovy[cam.id])
        X = np.eye(4)
        X[:3, :3] = np.asarray(cam.xmat).reshape(3, 3) @ _MJ_TO_CV
        X[:3, 3] = cam.xpos
        return CameraModel(view, self.width, self.height, fovy, intrinsics(*self.size, fovy), X)

    @property
    def size(self) -> tuple[int, int]:
        """Image (width, height) [px]."""
        return self.width, self.height

    def _free_camera(self, view: LookAt) -> CameraModel:
        az, el = np.deg2rad(view.azimuth_deg), np.deg2rad(view.elevation_deg)
        forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        X = np.eye(4)
        X[:3, :3] = np.column_stack([right, down, forward])
        X[:3, 3] = np.asarray(view.target) - view.distance * forward
        K = intrinsics(*self.size, view.fovy_deg)
        return CameraModel("free", self.width, self.height, view.fovy_deg, K, X)

    def _update(self, data: mujoco.MjData, view: str | LookAt) -> None:
        renderer = self._active
        if isinstance(view, LookAt):
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = view.target
            cam.distance = view.distance
            cam.azimuth = view.azimuth_deg
            cam.elevation = view.elevation_deg
            self.model.vis.global_.fovy = view.fovy_deg
            renderer.update_scene(data, camera=cam, scene_option=self._option)
        else:
            self.camera(data, view)  # names the allowed cameras on a typo
            renderer.update_scene(data, camera=view, scene_option=self._option)

    def rgb(self, data: mujoco.MjData, view: str | LookAt) -> npt.NDArray[np.uint8]:
        """Colour image (H, W, 3) uint8 of ``view`` in ``data``'s state."""
        self._update(data, view)
        return np.asarray(self._active.render(), dtype=np.uint8)

    def depth(self, data: mujoco.MjData, view: str | LookAt) -> FloatArray:
        """Ground-truth depth (H, W) [m] along the optical axis (tests and metrics only)."""
        renderer = self._active
        renderer.enable_depth_rendering()
        try:
            self._update(data, view)
            return np.asarray(renderer.render(), dtype=float)
        finally:
            renderer.disable_depth_rendering()

    def segmentation(self, data: mujoco.MjData, view: str | LookAt) -> npt.NDArray[np.int32]:
        """Ground-truth geom id of each pixel (H, W), -1 for the background (tests and metrics)."""
        renderer = self._active
        renderer.enable_segmentation_rendering()
        try:
            self._update(data, view)
            seg = np.asarray(renderer.render())
        finally:
            renderer.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def stereo(
        self, data: mujoco.MjData, left: str = "stereo_left", right: str = "stereo_right"
    ) -> StereoPair:
        """The colour images and cameras of a stereo pair in ``data``'s state."""
        return StereoPair(
            left=self.rgb(data, left),
            right=self.rgb(data, right),
            left_camera=self.camera(data, left),
            right_camera=self.camera(data, right),
            t=float(data.time),
        )
