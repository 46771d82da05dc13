"""The physics-mode tables of a run report: grasp, place, home, free-space moves, simulation health.

Each reads one block of ``summary.json`` (see the README, "The run directory") and is empty when
the block is missing, as in a kinematic run. Rows carry readable names; each value carries its
unit.
"""

from __future__ import annotations

from collections.abc import Callable

from trocar.results.html_format import (
    as_dict,
    as_number,
    count,
    force,
    millimetres,
    quantity_table,
    sig3,
    status,
    table,
    text,
    yes_no,
)

SUMMARY = "summary.json"
#: The collision checker of the free-space moves resolves distances up to this [m]: a smallest
#: clearance of this value means nothing came within it.
CLEARANCE_RESOLVED_M = 0.05
#: What each free-space move of the task goes from and to, by the phase that makes it.
MOVES = {
    "pick": "home to the pregrasp",
    "transport": "lift to above the port",
    "place": "retraction to above the place",
    "home": "place to home",
}


def _success(block: dict[str, object]) -> str | None:
    value = block.get("success")
    return None if not isinstance(value, bool) else status("success" if value else "failed")


def _reason(block: dict[str, object]) -> str | None:
    reason = block.get("reason")
    return text(reason) if isinstance(reason, str) and reason else None


def _scaled(value: object, scale: float, unit: str) -> str | None:
    number = as_number(value)
    return None if number is None else f"{sig3(number, scale)} {unit}".rstrip()


def millimetres_of(block: dict[str, object], key: str) -> str | None:
    """The length ``block[key]`` [m] in mm (:func:`millimetres`), None when it is not a number."""
    value = as_number(block.get(key))
    return None if value is None else millimetres(value)


def grasp_table(summary: dict[str, object]) -> str:
    """The grasp of the instrument by the hand (``grasp``)."""
    grasp = as_dict(summary.get("grasp"))
    forces = grasp.get("finger_forces_n")
    values = [as_number(v) for v in forces] if isinstance(forces, list) else []
    fingers = None
    if values and all(v is not None for v in values):
        fingers = ", ".join(sig3(v) for v in values) + " N"
    rows = [
        ("success", _success(grasp)),
        ("reason", _reason(grasp)),
        ("force closure", yes_no(grasp.get("force_closure"))),
        ("Ferrari-Canny epsilon (l1, after closing)", _scaled(grasp.get("epsilon"), 1.0, "")),
        ("finger forces after closing (fingers 1, 2, 3)", fingers),
        ("hand contacts with the instrument after closing", count(grasp.get("contacts"))),
        ("slip max (whole run)", millimetres_of(grasp, "slip_max_m")),
        ("slip rotation max (whole run)", _scaled(grasp.get("slip_max_rad"), 1e-3, "mrad")),
        ("slip max during the grasp (lift and hold)", millimetres_of(grasp, "slip_max_m_in_grasp")),
        ("slip range while in the port", millimetres_of(grasp, "slip_in_port_range_m")),
        ("lifted height", millimetres_of(grasp, "lifted_height_m")),
        ("grasp duration", _scaled(grasp.get("duration_s"), 1.0, "s")),
        ("MuJoCo warnings during the grasp", count(grasp.get("mujoco_warnings"))),
    ]
    return quantity_table(
        "Grasp",
        f"The grasp of the instrument by the hand, from {SUMMARY}, measured in the simulation "
        "from the tactile cells and the contacts of the hand with the instrument (slip: the "
        "instrument's pose in the palm frame against the one at the end of closing).",
        rows,
    )


def place_table(summary: dict[str, object]) -> str:
    """The instrument put back where it was picked (``place``)."""
    place = as_dict(summary.get("place"))
    margin = as_number(place.get("margin_rad"))
    return quantity_table(
        "Place",
        "The instrument put back where it was picked: its pose after the hand opened and rose, "
        f"against its resting pose before the pick, measured in the simulation ({SUMMARY}).",
        [
            ("success", _success(place)),
            ("reason", _reason(place)),
            (
                "position error (distance from where it was picked)",
                millimetres_of(place, "position_error_m"),
            ),
            ("height error (signed, up positive)", millimetres_of(place, "height_error_m")),
            ("rotation error", _scaled(place.get("rotation_error_rad"), 1e-3, "mrad")),
            ("release height above the resting pose", millimetres_of(place, "release_height_m")),
            (
                "smallest joint-limit margin of the place plan",
                None if margin is None else f"{sig3(margin)} rad",
            ),
            (
                "hand contacts with the instrument after the hand rose",
                count(place.get("hand_contacts_after_rise")),
            ),
        ],
    )


def home_table(summary: dict[str, object]) -> str:
    """The arm back at its start pose (``home``)."""
    home = as_dict(summary.get("home"))
    return quantity_table(
        "Home",
        f"The arm back at the scenario's start pose after the place, from {SUMMARY}.",
        [
            ("hand contacts with the instrument at home", count(home.get("hand_contacts"))),
            (
                "motion of the put-down instrument during the move home",
                millimetres_of(home, "instrument_moved_m"),
            ),
        ],
    )


def free_space_table(summary: dict[str, object]) -> str:
    """One row per collision-free move (``free_space``): planner, result, timing, clearance."""
    moves = as_dict(summary.get("free_space"))
    rows: list[list[str]] = []
    for name, block in ((k, as_dict(v)) for k, v in moves.items()):
        clearance = as_number(block.get("min_clearance_m"))
        at_cap = clearance is not None and clearance >= CLEARANCE_RESOLVED_M
        straight = as_number(block.get("straight_length_rad"))
        rows.append(
            [
                text(f"{name}: {MOVES[name]}" if name in MOVES else name),
                text(block.get("planner")),
                _success(block) or text(None),
                sig3(as_number(block.get("planning_time_s")), 1e-3),
                count(block.get("tries")) or text(None),
                yes_no(block.get("direct")) or text(None),
                ("&ge; " if at_cap else "") + sig3(clearance, 1e-3),
                sig3(as_number(block.get("path_length_rad"))),
                sig3(straight),
                sig3(as_number(block.get("duration_s"))),
                _reason(block) or "",
            ]
        )
    if not rows:
        return ""
    headers = ["move", "planner", "success", "planning [ms]", "tries", "straight line"]
    headers += ["smallest clearance [mm]", "path [rad]", "straight line [rad]", "duration [s]"]
    if any(row[-1] for row in rows):
        headers.append("reason")
    else:
        rows = [row[:-1] for row in rows]
    return (
        "<h2>Free-space moves</h2><p>The collision-free moves of the task, from "
        f'{SUMMARY}: "straight line" says whether the straight joint line was free (else the '
        "planner's path); the smallest clearance is that of the arm, hand and held instrument to "
        "the scene and to the arm itself on the re-check of the timed path, resolved up to "
        f"{CLEARANCE_RESOLVED_M * 1e3:.0f} mm (&ge; {CLEARANCE_RESOLVED_M * 1e3:.0f}: nothing "
        "within that distance); the path length is the joint-space length of the path, against "
        "that of the straight joint line; the duration is that of the timed move.</p>\n"
        + table(headers, rows)
    )


def _plain(value: float) -> str:
    return f"{value:.0f}" if value == int(value) else sig3(value)


_PHYSICS_KEYS: tuple[tuple[str, str, Callable[[float], str]], ...] = (
    ("mujoco_warnings", "MuJoCo warnings (whole run)", _plain),
    ("controller_tick_p50_s", "controller tick compute time p50", lambda v: f"{sig3(v, 1e-6)} µs"),
    ("controller_tick_p99_s", "controller tick compute time p99", lambda v: f"{sig3(v, 1e-6)} µs"),
    ("real_time_factor", "real-time factor (simulated / wall time)", _plain),
    ("saturated_ticks", "ticks with a saturated torque", _plain),
    ("torque_max_fraction", "largest |torque| / torque limit", _plain),
    ("joint_error_max_rad", "joint tracking error max", lambda v: f"{sig3(v, 1e-3)} mrad"),
    ("rcm_loop_ik_failures", "RCM loop IK failures", _plain),
    ("rim_force_max_n", "port rim contact force max (approach to retraction)", force),
    (
        "rim_contact_s",
        "time the shaft touches the rim (approach to retraction)",
        lambda v: f"{_plain(v)} s",
    ),
    ("tip_roll_rad", "roll of the planned tip frame about the shaft", lambda v: f"{_plain(v)} rad"),
)


def physics_table(summary: dict[str, object]) -> str:
    """Simulation health, timing and the RCM loop of a physics run."""
    loop = summary.get("rcm_loop")
    rows: list[tuple[str, str | None]] = [
        ("RCM tracking loop", text(loop) if isinstance(loop, str) else None)
    ]
    for key, label, shown in _PHYSICS_KEYS:
        value = as_number(summary.get(key))
        rows.append((label, None if value is None else shown(value)))
    note = summary.get("real_time_factor_note")
    extra = f" Real-time factor: {text(note)}." if isinstance(note, str) else ""
    return quantity_table("Physics simulation", f"From {SUMMARY}.{extra}", rows)


__all__ = [
    "free_space_table",
    "grasp_table",
    "home_table",
    "physics_table",
    "place_table",
]
