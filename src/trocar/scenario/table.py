"""The pick, tool-table and camera parts of a scenario: which instrument, where they lie, the light.

``[pick] instrument`` names the instrument the task picks. ``[[table.instruments]]`` entries
place instruments: ``name``, ``xy`` (world x, y of the body frame's origin, the handle/shaft
junction) [m] and ``yaw_deg`` (rotation about world z from the scene's resting orientation, shaft
along -y) [deg]; an instrument not listed keeps the scene's place. ``[table] jitter_xy`` [m] and
``jitter_yaw_deg`` [deg] add a seeded uniform offset to every instrument (x and y each within
+-jitter_xy, yaw within +-jitter_yaw_deg); a draw that puts an instrument off the table or on
another is drawn again (the same seed gives the same placement). ``[camera]`` sets the scene's
light scale (``light_scale``, a factor on every light), the stereo images' ``width`` and
``height`` [px] and ``servo_scale``, the size of the visual servo's frames as a fraction of them.

An instrument's footprint on the table is its handle (0.10 x 0.15 m) and its shaft (0.01 x
0.415 m) as rectangles in the table plane; it must lie inside the table top, and no two
footprints may meet (separating-axis test of the rectangles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.geometry.so3 import rot_z
from trocar.robots import instrument, scene
from trocar.scenario import fields as f
from trocar.scenario.errors import ScenarioError

#: Largest jitter [m] and [deg]: beyond them the instruments leave the stereo scan's view.
MAX_JITTER_XY = 0.1
MAX_JITTER_YAW_DEG = 90.0
#: Draws of a jittered placement before it is given up.
JITTER_DRAWS = 200
#: Default (x, y) of each instrument [m] (the scene's layout).
DEFAULT_XY = {name: scene.X_WI[k, :2, 3].copy() for k, name in enumerate(scene.INSTRUMENT_NAMES)}
_NAMES = scene.INSTRUMENT_NAMES


def _footprint(xy: FloatArray, yaw: float) -> list[tuple[FloatArray, FloatArray, float]]:
    """The handle and shaft rectangles (centre (2,), half sizes (2,), yaw [rad]) on the table."""
    hx, hy, hz = (float(v) / 2 for v in instrument.HANDLE_SIZE)
    R = rot_z(yaw)[:2, :2]
    handle = (xy + R @ np.array([0.0, hz]), np.array([hx, hz]), yaw)
    half = instrument.SHAFT_LENGTH / 2
    shaft = (xy + R @ np.array([0.0, -half]), np.array([instrument.SHAFT_DIAMETER / 2, half]), yaw)
    del hy
    return [handle, shaft]


def _corners(rect: tuple[FloatArray, FloatArray, float]) -> FloatArray:
    c, h, yaw = rect
    R = rot_z(yaw)[:2, :2]
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    return np.asarray(c + (signs * h) @ R.T)


def _overlap(
    a: tuple[FloatArray, FloatArray, float], b: tuple[FloatArray, FloatArray, float]
) -> bool:
    """Whether two rectangles meet (separating-axis test)."""
    ca, cb = _corners(a), _corners(b)
    for yaw in (a[2], b[2]):
        R = rot_z(yaw)[:2, :2]
        for axis in R.T:
            pa, pb = ca @ axis, cb @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def placement_problem(poses: dict[str, tuple[FloatArray, float]]) -> str:
    """Why a placement {name: (xy, yaw [rad])} is impossible ("" when it is fine)."""
    lo = scene.TABLE_CENTER_XY - scene.TABLE_SIZE / 2
    hi = scene.TABLE_CENTER_XY + scene.TABLE_SIZE / 2
    feet = {name: _footprint(xy, yaw) for name, (xy, yaw) in poses.items()}
    for name, rects in feet.items():
        corners = np.vstack([_corners(r) for r in rects])
        if np.any(corners < lo) or np.any(corners > hi):
            return (
                f"{name} lies off the table (its footprint reaches "
                f"x [{corners[:, 0].min():.3f}, {corners[:, 0].max():.3f}], y "
                f"[{corners[:, 1].min():.3f}, {corners[:, 1].max():.3f}] m; the table top spans x "
                f"[{lo[0]:.3f}, {hi[0]:.3f}], y [{lo[1]:.3f}, {hi[1]:.3f}] m)"
            )
    names = list(feet)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if any(_overlap(ra, rb) for ra in feet[a] for rb in feet[b]):
                return f"{a} and {b} overlap on the table"
    return ""


@dataclass(frozen=True, eq=False)
class TablePlacement(f.ArrayEquality):
    """Where one instrument lies: ``xy`` (2,) [m] of its body origin, ``yaw_deg`` about world z."""

    name: str
    xy: FloatArray
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        """Validate the name, the position and the yaw (|yaw| <= 180 deg)."""
        f.choice(self.name, "table.instruments.name", _NAMES)
        f.assign(self, "xy", f.vector(self.xy, "table.instruments.xy", length=2, unit="m"))
        yaw = f.real(self.yaw_deg, "table.instruments.yaw_deg", unit="deg", low=-180.0, high=180.0)
        f.assign(self, "yaw_deg", yaw)


@dataclass(frozen=True)
class TableSpec:
    """The instruments on the tool table (see the module docstring).

    Attributes:
        instruments: Placements of listed instruments (each name at most once).
        jitter_xy: Half-width of the seeded uniform offset in x and y [m], in [0, 0.1].
        jitter_yaw_deg: Half-width of the seeded uniform yaw offset [deg], in [0, 90].
    """

    instruments: tuple[TablePlacement, ...] = ()
    jitter_xy: float = 0.0
    jitter_yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        """Validate the ranges, the names (once each) and the placement without jitter."""
        f.assign(self, "instruments", tuple(self.instruments))
        f.assign(
            self,
            "jitter_xy",
            f.real(self.jitter_xy, "table.jitter_xy", unit="m", low=0.0, high=MAX_JITTER_XY),
        )
        yaw = f.real(
            self.jitter_yaw_deg,
            "table.jitter_yaw_deg",
            unit="deg",
            low=0.0,
            high=MAX_JITTER_YAW_DEG,
        )
        f.assign(self, "jitter_yaw_deg", yaw)
        seen: set[str] = set()
        for entry in self.instruments:
            if not isinstance(entry, TablePlacement):
                raise ScenarioError(
                    "table.instruments entries must be TablePlacement", key="table.instruments"
                )
            if entry.name in seen:
                raise ScenarioError(
                    f"table.instruments.name: {entry.name!r} is placed twice",
                    key="table.instruments",
                )
            seen.add(entry.name)
        problem = placement_problem(self.nominal())
        if problem:
            raise ScenarioError(f"table.instruments: {problem}", key="table.instruments")

    def nominal(self) -> dict[str, tuple[FloatArray, float]]:
        """Every instrument's (xy [m], yaw [rad]) without jitter."""
        out = {name: (DEFAULT_XY[name], 0.0) for name in _NAMES}
        for entry in self.instruments:
            out[entry.name] = (np.asarray(entry.xy), float(np.deg2rad(entry.yaw_deg)))
        return out

    def to_dict(self) -> dict[str, object]:
        """The ``[table]`` table."""
        return {
            "jitter_xy": self.jitter_xy,
            "jitter_yaw_deg": self.jitter_yaw_deg,
            "instruments": [
                {"name": e.name, "xy": e.xy.tolist(), "yaw_deg": e.yaw_deg}
                for e in self.instruments
            ],
        }


def instrument_poses(table: TableSpec, seed: int) -> dict[str, FloatArray]:
    """The commanded pose X_WI (4, 4) [m] of every instrument: placements plus seeded jitter.

    Raises:
        ScenarioError: no jitter draw of :data:`JITTER_DRAWS` keeps every instrument on the table
            and apart (key ``table.jitter_xy``).
    """
    nominal = table.nominal()
    rng = np.random.default_rng(seed)
    jittered = table.jitter_xy > 0.0 or table.jitter_yaw_deg > 0.0
    for _ in range(JITTER_DRAWS if jittered else 1):
        poses = {}
        for name, (xy, yaw) in nominal.items():
            dxy = rng.uniform(-table.jitter_xy, table.jitter_xy, 2) if jittered else np.zeros(2)
            dyaw = np.deg2rad(rng.uniform(-table.jitter_yaw_deg, table.jitter_yaw_deg))
            poses[name] = (xy + dxy, yaw + (float(dyaw) if jittered else 0.0))
        if not placement_problem(poses):
            break
    else:
        raise ScenarioError(
            f"table.jitter_xy: no seeded draw of {JITTER_DRAWS} keeps the instruments on the "
            "table and apart; lower table.jitter_xy or table.jitter_yaw_deg",
            key="table.jitter_xy",
        )
    out = {}
    for k, name in enumerate(_NAMES):
        xy, yaw = poses[name]
        X = np.array(scene.X_WI[k])
        X[:3, :3] = rot_z(yaw) @ X[:3, :3]
        X[:2, 3] = xy
        out[name] = frozen(X)
    return out


@dataclass(frozen=True)
class PickSpec:
    """The instrument the task picks (``instrument_1`` .. ``instrument_4``)."""

    instrument: str = "instrument_1"

    def __post_init__(self) -> None:
        """Validate the name."""
        f.choice(self.instrument, "pick.instrument", _NAMES)


#: Light scales the perception is specified for; outside them the scene is too dark or washed out.
LIGHT_SCALE_RANGE = (0.2, 3.0)


@dataclass(frozen=True)
class CameraSpec:
    """The stereo cameras' image size [px] and the scene's light scale.

    Attributes:
        light_scale: Factor on every light of the scene, in [0.2, 3] (perception is specified
            for 0.6 to 1.4).
        width: Image width [px], int in [64, 4096].
        height: Image height [px], int in [48, 4096].
        servo_scale: Size of the visual servo's frames as a fraction of ``width`` x ``height``,
            in [0.25, 1] (the scan and the final pose estimate use the full size).
    """

    light_scale: float = 1.0
    width: int = 1280
    height: int = 720
    servo_scale: float = 0.5

    def __post_init__(self) -> None:
        """Validate the ranges."""
        low, high = LIGHT_SCALE_RANGE
        scale = f.real(self.light_scale, "camera.light_scale", unit="", low=low, high=high)
        f.assign(self, "light_scale", scale)
        f.assign(self, "width", f.integer(self.width, "camera.width", low=64, high=4096))
        f.assign(self, "height", f.integer(self.height, "camera.height", low=48, high=4096))
        servo = f.real(self.servo_scale, "camera.servo_scale", unit="", low=0.25, high=1.0)
        f.assign(self, "servo_scale", servo)


def table_from_dict(value: object) -> TableSpec:
    """Parse a ``[table]`` table (with its ``[[table.instruments]]`` entries)."""
    table = f.table(value, "table")
    f.check_keys(table, ("instruments", "jitter_xy", "jitter_yaw_deg"), "table")
    entries = table.get("instruments", [])
    if not isinstance(entries, list):
        raise ScenarioError(
            f"table.instruments must be an array of tables ([[table.instruments]]), got "
            f"{entries!r}",
            key="table.instruments",
        )
    placements = []
    for i, entry in enumerate(entries):
        item = f.table(entry, f"table.instruments[{i}]")
        f.check_keys(item, ("name", "xy", "yaw_deg"), "table.instruments")
        if "name" not in item or "xy" not in item:
            missing = "name" if "name" not in item else "xy"
            raise ScenarioError(
                f"table.instruments.{missing} is required in each [[table.instruments]] entry "
                "(keys: name, xy [m], yaw_deg [deg])",
                key=f"table.instruments.{missing}",
            )
        placements.append(TablePlacement(item["name"], item["xy"], item.get("yaw_deg", 0.0)))  # type: ignore[arg-type]
    return TableSpec(
        tuple(placements),
        table.get("jitter_xy", 0.0),  # type: ignore[arg-type]
        table.get("jitter_yaw_deg", 0.0),  # type: ignore[arg-type]
    )


__all__ = [
    "CameraSpec",
    "PickSpec",
    "TablePlacement",
    "TableSpec",
    "instrument_poses",
    "placement_problem",
    "table_from_dict",
]
