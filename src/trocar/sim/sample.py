"""What the world senses at one control tick: one frozen :class:`WorldSample`.

:meth:`trocar.sim.world.World.sense` fills every field from the simulation (MuJoCo's sites and
bodies, its contacts, its touch sensors, the instrument tracker and the attached wall model); the
tick loop (:mod:`trocar.sim.loop`) logs the samples, and the log columns of a run are derived from
the fields (:func:`column_names`): a new sensor is one new field here and one line in
:meth:`~trocar.sim.world.World.sense`. A field whose metadata says ``column=False`` is kept in
memory but not written to the time series (poses, the 96 tactile cells); one whose metadata
says ``every=n`` is written on every ``n``-th row only (the other rows read NaN), which keeps the
file small for what a replay needs at a lower rate (the finger joints, the instruments' poses).

Column names: a scalar field gives one column of its name; a field of 3 values ``name_x``,
``name_y``, ``name_z``; a field of ``k`` values ``name1`` .. ``namek``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from trocar.geometry import single
from trocar.geometry.arrays import FloatArray

#: Field metadata: ``shape`` of an array field (the log needs it to shape an empty run),
#: ``column`` False for a field kept out of the time series, ``every`` the row stride of a column
#: logged at a lower rate.
#: Row stride of the pose columns a replay needs (every 10th 1 kHz tick: 100 Hz).
REPLAY_EVERY = 10


@dataclass(frozen=True, slots=True)
class WorldSample:
    """The measured state of the world before the command of a tick.

    Attributes:
        t: Simulated time [s].
        q: Arm joint positions (7,) [rad].
        qd: Arm joint velocities (7,) [rad/s].
        hand_qpos: Hand joint positions (8,) [rad] (``bh282.JOINT_NAMES`` order); columns
            ``hand_qpos1..8`` at 100 Hz.
        tip: Tip of the task's instrument (3,) [m] in W (its ``_tip`` site).
        axis: Unit shaft direction toward the tip (3,) in W (z of its ``_axis`` site).
        flange: Flange origin (3,) [m] in W.
        R_WT: Orientation of the instrument's axis site (3, 3).
        X_WI: The tracker's pose of the instrument body (4, 4) [m] (with the tracker's noise).
        wall_force: Magnitude of the abdominal wall's force on the shaft [N] (0 with no wall).
        wall_active: Whether the shaft crosses the wall where the wall model acts.
        rim_force: Normal force of the instrument's contacts with the phantom [N] (the port rim).
        slip_m: Instrument position in the palm frame against the grasp reference [m] (NaN when
            no grasp is held, see :meth:`~trocar.sim.world.World.hold`).
        slip_rad: The same for the rotation [rad].
        tactile: The 96 touch cells [N] (``bh282.TACTILE_SENSORS`` order).
        instrument_qpos: True free-joint state of every instrument (4, 7)
            (``scene.INSTRUMENT_NAMES`` order; position [m] then quaternion wxyz), no tracker
            noise; columns
            ``instrument_qpos1..28`` (instrument k's seven values at ``7 (k - 1) + 1..7``) at
            100 Hz.
        wall_force_vec: The abdominal wall's force on the shaft (3,) [N] in W (zero with none).
        patient_offset: How far the patient (trocar point, wall, phantom) has moved from its rest
            place (3,) [m] in W (zero without a fault that moves it).
        tracker_ok: Whether the instrument tracker sees the instrument (False in a dropout; the
            pose ``X_WI`` is then the last one it saw).
        tracker_age_s: How long before ``t`` the tracker measured ``X_WI`` (its time stamp) [s]
            (0 for a perfect tracker; its latency and sampling otherwise).
    """

    t: float
    q: FloatArray = field(metadata={"shape": (7,)})
    qd: FloatArray = field(metadata={"shape": (7,)})
    hand_qpos: FloatArray = field(metadata={"shape": (8,), "every": REPLAY_EVERY})
    tip: FloatArray = field(metadata={"shape": (3,)})
    axis: FloatArray = field(metadata={"shape": (3,)})
    flange: FloatArray = field(metadata={"shape": (3,)})
    R_WT: FloatArray = field(metadata={"shape": (3, 3), "column": False})
    X_WI: FloatArray = field(metadata={"shape": (4, 4), "column": False})
    wall_force: float
    wall_active: bool
    rim_force: float
    slip_m: float
    slip_rad: float
    tactile: FloatArray = field(metadata={"shape": (96,), "column": False})
    instrument_qpos: FloatArray = field(
        default_factory=lambda: np.full((4, 7), np.nan),
        metadata={"shape": (4, 7), "every": REPLAY_EVERY},
    )
    wall_force_vec: FloatArray = field(
        default_factory=lambda: np.zeros(3), metadata={"shape": (3,), "column": False}
    )
    patient_offset: FloatArray = field(
        default_factory=lambda: np.zeros(3), metadata={"shape": (3,), "column": False}
    )
    tracker_ok: bool = field(default=True, metadata={"column": False})
    tracker_age_s: float = field(default=0.0, metadata={"column": False})


def slip(X_HI0: FloatArray, X_HI: FloatArray) -> tuple[float, float]:
    """Slip of the grasp ``X_HI`` against ``X_HI0``: (position [m], rotation angle [rad])."""
    dp = single.norm(X_HI[:3, 3] - X_HI0[:3, 3])
    return dp, single.rotation_distance(X_HI0[:3, :3], X_HI[:3, :3])


def logged_fields(cls: type) -> tuple[str, ...]:
    """Names of the fields of a sample dataclass that become time-series columns."""
    return tuple(f.name for f in fields(cls) if f.metadata.get("column", True))


def row_strides(cls: type) -> dict[str, int]:
    """The row stride of each field of a sample dataclass logged at a lower rate (``every``)."""
    return {f.name: int(f.metadata["every"]) for f in fields(cls) if "every" in f.metadata}


def empty_arrays(cls: type) -> dict[str, np.ndarray]:
    """Arrays of zero rows with each field's shape (strings for ``str`` fields)."""
    out: dict[str, np.ndarray] = {}
    for f in fields(cls):
        shape = tuple(f.metadata.get("shape", ()))
        dtype = np.str_ if f.type in ("str", str) else np.float64
        out[f.name] = np.zeros((0, *shape), dtype=dtype)
    return out


def column_names(name: str, values: np.ndarray) -> list[str]:
    """The time-series columns of one logged field with rows ``values`` (n, ...)."""
    if values.ndim == 1:
        return [name]
    width = int(np.prod(values.shape[1:]))
    if width == 3:
        return [f"{name}_{c}" for c in "xyz"]
    return [f"{name}{j + 1}" for j in range(width)]


__all__ = [
    "REPLAY_EVERY",
    "WorldSample",
    "column_names",
    "empty_arrays",
    "logged_fields",
    "row_strides",
    "slip",
]
