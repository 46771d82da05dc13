"""The trocar port of a scenario: one of the scene's ports F1..F4, or a custom pose."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.geometry.se3 import make_pose
from trocar.geometry.so3 import matrix_from_quaternion, quaternion_from_matrix, rot_x
from trocar.robots import scene
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError

#: Allowed values of ``port.name``: the scene's ports and ``"custom"``.
PORT_CHOICES = (*scene.PORT_NAMES, "custom")
#: Allowed values of ``port.source``: the scene's known pose, or the stereo estimate of the port.
PORT_SOURCES = ("known", "vision")
#: Largest sensible coordinate of a custom port [m]: the arm reaches about 1.3 m from its base
#: and the OR scene is a few metres across; farther ports are only out of reach.
MAX_PORT_COORDINATE = 10.0


@dataclass(frozen=True, eq=False)
class PortSpec(f.ArrayEquality):
    """The trocar port: its name and fulcrum pose ``X_WF`` in the world.

    Build it with :meth:`named` (``"F1"`` .. ``"F4"``, the poses of
    :data:`trocar.robots.scene.X_WF`) or :meth:`custom`. {F} has z along the outward normal of the
    body surface: the interior is on its -z side.

    Attributes:
        name: ``"F1"`` .. ``"F4"`` or ``"custom"``.
        X_WF: Fulcrum pose in the world (4, 4) [m]; for a named port exactly the scene's.
        rotation_x: For a custom port given by a rotation about world x [rad], else None.
        quaternion_wxyz: For a custom port given by a quaternion (w, x, y, z), as given (it is
            normalised only to build ``X_WF``), else None.
        source: Where the task takes the port's pose from: ``"known"`` (``X_WF``) or
            ``"vision"`` (the stereo estimate of the opening, :mod:`trocar.perception.ports`).
    """

    name: str
    X_WF: FloatArray
    rotation_x: float | None = None
    quaternion_wxyz: FloatArray | None = None
    source: str = "known"

    def __post_init__(self) -> None:
        """Check the name and that ``X_WF`` is a rigid transform (the scene's for F1..F4).

        Raises:
            ScenarioError: an unknown name, a malformed pose, or a named port whose pose is not
                the scene's.
        """
        f.choice(self.name, "port.name", PORT_CHOICES)
        f.choice(self.source, "port.source", PORT_SOURCES)
        if self.rotation_x is not None:
            f.assign(self, "rotation_x", f.real(self.rotation_x, "port.rotation_x", unit="rad"))
        if self.quaternion_wxyz is not None:
            q = f.vector(self.quaternion_wxyz, "port.quaternion_wxyz", length=4, unit="")
            f.assign(self, "quaternion_wxyz", q)
        X = np.asarray(self.X_WF, dtype=np.float64)
        R = X[:3, :3] if X.shape == (4, 4) else np.zeros((3, 3))
        rigid = (
            X.shape == (4, 4)
            and bool(np.all(np.isfinite(X)))
            and np.array_equal(X[3], [0.0, 0.0, 0.0, 1.0])
            and np.allclose(R.T @ R, np.eye(3), atol=1e-9)
            and np.linalg.det(R) > 0.0
        )
        if not rigid:
            raise ScenarioError(
                f"port.X_WF must be a rigid transform (4, 4) with a rotation, got {X.tolist()}",
                key="port.X_WF",
            )
        named = self.name in scene.PORT_NAMES
        if named and not np.array_equal(X, scene.X_WF[scene.PORT_NAMES.index(self.name)]):
            raise ScenarioError(
                f"port.X_WF of port {self.name!r} must be the scene's pose "
                "trocar.robots.scene.X_WF; use port.name = 'custom' for another pose",
                key="port.X_WF",
            )
        f.assign(self, "X_WF", frozen(X))

    @classmethod
    def named(cls, name: str) -> PortSpec:
        """One of the scene's ports ``"F1"`` .. ``"F4"``.

        Raises:
            ScenarioError: ``name`` is not one of them.
        """
        f.choice(name, "port.name", scene.PORT_NAMES)
        return cls(name, scene.X_WF[scene.PORT_NAMES.index(name)])

    @classmethod
    def custom(
        cls,
        position: object,
        *,
        rotation_x: object = None,
        quaternion_wxyz: object = None,
    ) -> PortSpec:
        """A port at ``position`` (3,) [m] in the world, rotated about world x or by a quaternion.

        Args:
            position: Trocar point in the world [m], 3 numbers in
                [-:data:`MAX_PORT_COORDINATE`, :data:`MAX_PORT_COORDINATE`].
            rotation_x: Rotation of {F} about world x [rad], |angle| <= pi (like F1..F4).
            quaternion_wxyz: Orientation of {F} as a nonzero quaternion (w, x, y, z).

        With neither rotation given, {F} is the world orientation (z up).

        Raises:
            ScenarioError: a malformed value, or both rotations given.
        """
        p = f.vector(position, "port.position", length=3, unit="m")
        why = "the arm reaches about 1.3 m from its base"
        for i, value in enumerate(p.tolist()):
            f.within(
                value,
                f"port.position[{i}]",
                unit="m",
                low=-MAX_PORT_COORDINATE,
                high=MAX_PORT_COORDINATE,
                why=why,
            )
        if rotation_x is not None and quaternion_wxyz is not None:
            raise ScenarioError(
                "port.rotation_x and port.quaternion_wxyz are exclusive: give one of them",
                key="port.quaternion_wxyz",
            )
        if quaternion_wxyz is not None:
            q = f.vector(quaternion_wxyz, "port.quaternion_wxyz", length=4, unit="")
            if not np.any(q):
                raise ScenarioError(
                    "port.quaternion_wxyz must be a nonzero quaternion (w, x, y, z), got "
                    f"{q.tolist()}",
                    key="port.quaternion_wxyz",
                )
            # Scaled to a largest element of 1, no finite quaternion overflows or underflows.
            R = matrix_from_quaternion(q / np.max(np.abs(q)))
            return cls("custom", make_pose(R, p), quaternion_wxyz=q)
        angle = f.real(
            0.0 if rotation_x is None else rotation_x,
            "port.rotation_x",
            unit="rad",
            low=-np.pi,
            high=np.pi,
        )
        return cls("custom", make_pose(rot_x(angle), p), rotation_x=angle)

    def to_dict(self) -> dict[str, Any]:
        """The port table: the name, and for a custom port its position and rotation."""
        if self.name != "custom":
            return {"name": self.name, "source": self.source}
        out: dict[str, Any] = {
            "name": "custom",
            "source": self.source,
            "position": self.X_WF[:3, 3].tolist(),
        }
        if self.quaternion_wxyz is not None:
            out["quaternion_wxyz"] = self.quaternion_wxyz.tolist()
        elif self.rotation_x is not None:
            out["rotation_x"] = self.rotation_x
        else:
            out["quaternion_wxyz"] = quaternion_from_matrix(self.X_WF[:3, :3]).tolist()
        return out
