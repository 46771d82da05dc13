"""Constants of the operating-room scene (the paper's layout) and the writer of its MJCF.

World frame W: z up, floor at z = 0. The robot base B (iiwa link 0) is at :data:`X_WB`, on a
0.5 x 0.5 x 1.0 pedestal; the hand is mounted on the ``flange`` site through
:data:`trocar.robots.bh282.X_EH` (the hand model's root body is the flange frame).

Abdomen phantom: a green arch extruded along world x over [0.33, 0.73], spanning y
[-0.434, 0.386] and z [0.994, 1.404], resting on a patient table. The four ports F1..F4 do not lie
on one circle, so the cross-section (in the y-z plane) is a convex polygon built from the ports:
each port's edge is the line through the port perpendicular to its normal, neighbouring port edges
meet at their intersections, a flat top at z = 1.404 cuts the F2/F3 corner, and vertical side
walls at y = 0.386 and y = -0.434 close it down to z = 0.994. Every edge is a solid slab of
:data:`WALL_THICKNESS` inward from the outer surface (slabs overlap at the corners, so the shell
has no slit). Each port's slab is split around an hourglass opening (a funnel, since the port site
and its fulcrum plane z_F = 0 lie on the outer surface and the wall is on the -z_F side): four
boxes around a square of half-size :data:`PORT_SQUARE_HALF`, and inside the square
:data:`PORT_LAYERS` layers of 12 boxes each, whose inner faces form regular 12-gons centred on the
port axis. The opening is the envelope of a 10 mm shaft (radius a = 5 mm) pivoting about the port
site by up to :data:`PORT_TILT_MAX` (47 deg, 2 deg of margin over the 45 deg that RP3b pivots) in
any direction: a point at depth d and distance rho from the axis is at distance
rho cos(theta) - d sin(theta) from such a shaft's axis, so the shaft clears every point with
rho >= r(d) = a / cos(theta_max) + d tan(theta_max). Each layer's inradius is r at its deeper
face, so the staircase never enters the envelope: the shaft touches the rim at theta_max (toward
a 12-gon face; a little later toward a corner) and not before. Its narrowest layer, at the
surface, has an inradius of r(h) = 8.4 mm for layers h = 1 mm thick. No opening can give both
1 mm of clearance on the axis and a 45 deg tilt: a shaft tilted by theta about a point of a
circle's plane reaches a / cos(theta) from the point in that plane, 7.07 mm at 45 deg.
Port site ``fulcrum_Fk`` sits at the port on the outer surface, its frame the pure rotation about
world x of the paper's layout (z = outward normal), exactly.

Instruments: four copies of ``instrument.xml`` named ``instrument_1`` .. ``instrument_4``, free
bodies lying on the tool table with the shaft pointing along -y (away from the robot) and the
handle's 0.05 m side vertical, at x = -0.6, -0.4, -0.2, 0.0 (the original layout). The original
gave y = -0.53, z = 1.036: we put the handle/shaft junction (the body origin) at y = -0.53, so
the handle spans y [-0.53, -0.38] and the tip reaches y = -0.945 (the table spans y
[-1.067, -0.267]), and z = 1.040 so that the handle rests on the table top (z = 1.015) without
the 4 mm interpenetration that 1.036 would give. All four handles are reachable by a top-down
grasp (flange pointing down, hand above the handle, the grasp centre on the handle centre), with
the joints inside their limits and the upper arm pointing up: see ``tests/test_models.py``, which
checks this with a damped least-squares solve on the scene model. No instrument had to move.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen
from trocar.robots import asset_path, bh282, instrument
from trocar.robots.bh282 import format_numbers as _n


def _pose(R: FloatArray, p: FloatArray) -> FloatArray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def _rot_x(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


#: Pose of the robot base B in the world [m].
X_WB = frozen(_pose(np.eye(3), np.array([0.0, 0.0, 1.0])))
#: Pedestal size (x, y, z) [m], centred under the base.
PEDESTAL_SIZE = frozen([0.5, 0.5, 1.0])

#: Tool table: top centre (x, y), top size (x, y), top height and thickness [m].
TABLE_CENTER_XY = frozen([-0.503, -0.667])
TABLE_SIZE = frozen([1.5, 0.8])
TABLE_TOP_Z = 1.015
TABLE_THICKNESS = 0.03

#: Trocar ports: names, positions in W [m] and rotation about world x [rad] (the paper's layout).
PORT_NAMES = ("F1", "F2", "F3", "F4")
PORT_POSITIONS = frozen(
    [
        [0.526212, 0.213600, 1.341008],
        [0.529996, 0.059271, 1.398114],
        [0.523540, -0.108797, 1.398272],
        [0.523540, -0.259344, 1.335326],
    ]
)
PORT_ANGLES = frozen([-0.477707, -0.271542, 0.305399, 0.557652])
#: Port (fulcrum) frames X_WF, shape (4, 4, 4); z is the outward normal of the phantom.
X_WF = frozen(
    np.stack([_pose(_rot_x(a), p) for a, p in zip(PORT_ANGLES, PORT_POSITIONS, strict=True)])
)
FULCRUM_SITES = tuple(f"fulcrum_{name}" for name in PORT_NAMES)

#: Phantom extent in W [m] and wall geometry [m].
PHANTOM_X = frozen([0.33, 0.73])
PHANTOM_Y = frozen([-0.434, 0.386])
PHANTOM_Z = frozen([0.994, 1.404])
WALL_THICKNESS = 0.010
#: Largest pivot angle of a shaft of :data:`PORT_SHAFT_DIAMETER` about the port site that the
#: opening clears [rad], and the number of rim layers through the wall.
PORT_TILT_MAX = float(np.deg2rad(47.0))
PORT_SHAFT_DIAMETER = instrument.SHAFT_DIAMETER
PORT_LAYERS = 10
#: Half-size of the square cut out around each opening, and number of boxes per rim layer [m].
PORT_SQUARE_HALF = 0.019
PORT_RING_BOXES = 12


def port_rim_radii() -> FloatArray:
    """Inradius of each rim layer, from the outer surface inward (:data:`PORT_LAYERS`,) [m].

    Layer i spans depths [i h, (i + 1) h] below the surface, h = T / :data:`PORT_LAYERS`, and has
    the inradius r((i + 1) h) of its deeper face, r(d) = a / cos(theta_max) + d tan(theta_max)
    (see the module docstring).
    """
    h = WALL_THICKNESS / PORT_LAYERS
    depth = h * np.arange(1, PORT_LAYERS + 1)
    a = PORT_SHAFT_DIAMETER / 2
    return np.asarray(a / np.cos(PORT_TILT_MAX) + depth * np.tan(PORT_TILT_MAX))


#: Instruments: names and poses X_WI of their body frames (see the module docstring).
INSTRUMENT_NAMES = tuple(f"instrument_{k}" for k in range(1, 5))
INSTRUMENT_X = frozen([-0.6, -0.4, -0.2, 0.0])
INSTRUMENT_Y = -0.53
INSTRUMENT_Z = TABLE_TOP_Z + 0.025
X_WI = frozen(
    np.stack(
        [_pose(_rot_x(np.pi / 2), np.array([x, INSTRUMENT_Y, INSTRUMENT_Z])) for x in INSTRUMENT_X]
    )
)

#: Fixed overview camera: name, position and the point it looks at in W [m].
OVERVIEW_CAMERA = "overview"
OVERVIEW_POS = frozen([2.3, -2.7, 2.7])
OVERVIEW_TARGET = frozen([-0.15, -0.3, 1.35])


def phantom_profile() -> tuple[FloatArray, FloatArray]:
    """Outer cross-section of the phantom in the (y, z) plane.

    Returns:
        The polygon's vertices (8, 2) [m], from the bottom of the +y side wall over the top to the
        bottom of the -y side wall, and the rotation about world x of each of its 7 edges (7,)
        [rad] (an edge's outward normal is (-sin, cos) of it in (y, z)).
    """
    normals = np.stack([-np.sin(PORT_ANGLES), np.cos(PORT_ANGLES)], axis=1)
    points = PORT_POSITIONS[:, 1:]

    def meet(n1: FloatArray, c1: float, n2: FloatArray, c2: float) -> FloatArray:
        return np.asarray(np.linalg.solve(np.stack([n1, n2]), np.array([c1, c2])))

    c = np.einsum("ij,ij->i", normals, points)
    side_p, side_m = np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    top = np.array([0.0, 1.0])
    y_max, y_min, z_top, z_bottom = PHANTOM_Y[1], PHANTOM_Y[0], PHANTOM_Z[1], PHANTOM_Z[0]
    vertices = np.stack(
        [
            [y_max, z_bottom],
            meet(side_p, y_max, normals[0], c[0]),
            meet(normals[0], c[0], normals[1], c[1]),
            meet(normals[1], c[1], top, z_top),
            meet(top, z_top, normals[2], c[2]),
            meet(normals[2], c[2], normals[3], c[3]),
            meet(normals[3], c[3], side_m, -y_min),
            [y_min, z_bottom],
        ]
    )
    angles = np.array([-np.pi / 2, PORT_ANGLES[0], PORT_ANGLES[1], 0.0, PORT_ANGLES[2]])
    angles = np.append(angles, [PORT_ANGLES[3], np.pi / 2])
    return vertices, angles


def _quat_x(angle: float) -> FloatArray:
    return np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])


def _quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


Box = tuple[str, FloatArray, FloatArray, FloatArray]


def _slab_piece(
    name: str, frame: tuple[FloatArray, FloatArray, FloatArray], lo: FloatArray, hi: FloatArray
) -> Box:
    """The box [lo, hi] of a slab frame (origin, rotation, quat) as (name, centre, quat, half)."""
    origin, R, quat = frame
    return name, origin + R @ ((lo + hi) / 2), quat, (hi - lo) / 2


def _rim_boxes(port: str, origin: FloatArray, R: FloatArray, quat: FloatArray) -> list[Box]:
    """The rim layers of a port, as (name, centre in W, quat wxyz, half sizes) [m].

    Box j of a layer spans its 12-gon sector from the layer's inradius out to the farthest point
    of the square of :data:`PORT_SQUARE_HALF` in that sector.
    """
    a, n = PORT_SQUARE_HALF, PORT_RING_BOXES
    h = WALL_THICKNESS / PORT_LAYERS
    boxes: list[Box] = []
    for j in range(n):
        phi = 2.0 * np.pi * j / n
        psi = phi + np.linspace(-np.pi / n, np.pi / n, 61)
        r_out = float(np.max(a / np.maximum(np.abs(np.cos(psi)), np.abs(np.sin(psi))))) + 0.001
        q_ring = _quat_mul(quat, np.array([np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)]))
        for i, r in enumerate(port_rim_radii()):
            half = np.array([(r_out - r) / 2, r_out * np.tan(np.pi / n), h / 2])
            rho, z = (r + r_out) / 2, -(i + 0.5) * h
            centre = origin + R @ np.array([rho * np.cos(phi), rho * np.sin(phi), z])
            boxes.append((f"phantom_{port}_rim_{i}_{j:02d}", centre, q_ring, half))
    return boxes


def _phantom_boxes() -> list[Box]:
    """Convex pieces of the phantom shell: (name, centre in W, quat wxyz, half sizes) [m]."""
    vertices, angles = phantom_profile()
    T = WALL_THICKNESS
    boxes: list[Box] = []
    port_of_edge = {1: 0, 2: 1, 4: 2, 5: 3}
    n_edges = len(angles)
    for e in range(n_edges):
        R = _rot_x(float(angles[e]))
        quat = _quat_x(float(angles[e]))
        if e in port_of_edge:
            origin = PORT_POSITIONS[port_of_edge[e]]
        else:
            mid = (vertices[e] + vertices[e + 1]) / 2
            origin = np.array([PHANTOM_X.mean(), *mid])
        # Edge ends in the slab coordinate u (along the edge), extended into the corners.
        u = [float(R[:, 1] @ (np.array([0.0, *vertices[i]]) - origin)) for i in (e, e + 1)]
        grow = [0.0, 0.0]
        if e > 0:
            grow[0] = T * np.tan(abs(angles[e] - angles[e - 1]) / 2)
        if e < n_edges - 1:
            grow[1] = T * np.tan(abs(angles[e + 1] - angles[e]) / 2)
        u_lo, u_hi = min(u) - grow[u.index(min(u))], max(u) + grow[u.index(max(u))]
        x_lo, x_hi = (float(v) - origin[0] for v in PHANTOM_X)
        frame = (origin, R, quat)
        if e not in port_of_edge:
            lo, hi = np.array([x_lo, u_lo, -T]), np.array([x_hi, u_hi, 0.0])
            boxes.append(_slab_piece(f"phantom_wall_{e}", frame, lo, hi))
            continue
        port = PORT_NAMES[port_of_edge[e]]
        a = PORT_SQUARE_HALF
        corners = np.array(
            [
                [[x_lo, u_lo, -T], [x_hi, -a, 0.0]],
                [[x_lo, a, -T], [x_hi, u_hi, 0.0]],
                [[x_lo, -a, -T], [-a, a, 0.0]],
                [[a, -a, -T], [x_hi, a, 0.0]],
            ]
        )
        for i, (low, high) in enumerate(corners):
            boxes.append(_slab_piece(f"phantom_{port}_wall_{i}", frame, low, high))
        boxes += _rim_boxes(port, origin, R, quat)
    return boxes


def _el(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrs.items()})


def _look_at(pos: FloatArray, target: FloatArray) -> str:
    """MJCF ``xyaxes`` of a camera at ``pos`` looking at ``target`` with world z up."""
    forward = (target - pos) / np.linalg.norm(target - pos)
    x = np.cross(forward, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return _n(*x, *y)


def _static_world(world: ET.Element) -> None:
    """Add floor, lights, pedestal, tables, phantom with ports and the overview camera."""
    _el(world, "light", name="key", pos="0.5 -1.5 4", dir="-0.1 0.3 -1", directional="true")
    _el(
        world,
        "light",
        name="fill",
        pos="-1 1 3",
        dir="0.3 -0.3 -1",
        directional="true",
        castshadow="false",
        diffuse="0.3 0.3 0.3",
    )
    _el(world, "geom", name="floor", type="plane", size="0 0 0.05", material="scene_floor")
    _el(
        world,
        "camera",
        name=OVERVIEW_CAMERA,
        pos=_n(*OVERVIEW_POS),
        xyaxes=_look_at(OVERVIEW_POS, OVERVIEW_TARGET),
        fovy="50",
    )
    half = PEDESTAL_SIZE / 2
    _el(
        world,
        "geom",
        name="pedestal",
        type="box",
        pos=_n(0, 0, half[2]),
        size=_n(*half),
        material="scene_pedestal",
    )
    tx, ty = TABLE_CENTER_XY
    hx, hy = TABLE_SIZE / 2
    t = TABLE_THICKNESS / 2
    table = _el(world, "body", name="tool_table", pos=_n(tx, ty, TABLE_TOP_Z - t))
    _el(
        table, "geom", name="tool_table_top", type="box", size=_n(hx, hy, t), material="scene_table"
    )
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg_h = (TABLE_TOP_Z - 2 * t) / 2
        _el(
            table,
            "geom",
            name=f"tool_table_leg_{i}",
            type="box",
            size=_n(0.025, 0.025, leg_h),
            pos=_n(sx * (hx - 0.05), sy * (hy - 0.05), -t - leg_h),
            material="scene_table",
        )
    z0 = float(PHANTOM_Z[0])
    _el(
        world,
        "geom",
        name="patient_table",
        type="box",
        material="scene_pedestal",
        pos=_n(PHANTOM_X.mean(), PHANTOM_Y.mean(), z0 / 2),
        size=_n(
            (PHANTOM_X[1] - PHANTOM_X[0]) / 2 + 0.05,
            (PHANTOM_Y[1] - PHANTOM_Y[0]) / 2 + 0.05,
            z0 / 2,
        ),
    )
    phantom = _el(world, "body", name="phantom")
    for name, centre, quat, size in _phantom_boxes():
        _el(
            phantom,
            "geom",
            name=name,
            type="box",
            pos=_n(*centre),
            quat=_n(*quat),
            size=_n(*size),
            material="scene_phantom",
        )
    for name, angle, p in zip(FULCRUM_SITES, PORT_ANGLES, PORT_POSITIONS, strict=True):
        _el(
            phantom,
            "site",
            name=name,
            pos=_n(*p),
            quat=_n(*_quat_x(float(angle))),
            size="0.004",
            rgba="1 0 0 1",
        )


def _children(root: ET.Element, section: str) -> list[ET.Element]:
    """Deep copies of the children of every ``section`` element of a model."""
    return [copy.deepcopy(child) for block in root.findall(section) for child in block]


#: Arm bodies whose geoms overlap by construction (the base is static, which turns off MuJoCo's
#: parent filter for link 1; the link 5 capsule reaches past the wrist centre into link 7).
ARM_EXCLUDES = (("iiwa_base", "iiwa_link_1"), ("iiwa_link_5", "iiwa_link_7"))

#: Contact parameters of every hand-instrument geom pair (explicit ``<pair>`` elements): condim 4
#: and the friction MuJoCo would take by default (the larger of the hand's 1.0 and the
#: instrument's 0.8, torsional 0.005 m, rolling 1e-4), :data:`GRIP_SOLREF`, :data:`GRIP_SOLIMP`
#: and :data:`GRIP_SOLREFFRICTION`.
GRIP_FRICTION = (1.0, 1.0, 0.005, 0.0001, 0.0001)
#: Reference of the friction rows of the hand-instrument contacts (time constant [s], damping
#: ratio). MuJoCo's friction is a velocity-level constraint: its reference acceleration is
#: ``-b v`` with ``b = 2 / (d_max t_c)``, and the constraint acceleration it enforces leaves out
#: the centripetal term ``J_dot qdot``. When the arm turns a held instrument at ``omega`` about an
#: axis ``r`` away, that term (``~omega^2 r``) is balanced by a steady slip ``v = omega^2 r / b``:
#: the instrument creeps outward through a grip far inside its friction cone (measured on rp3b:
#: 13 mm over the transport with the default ``t_c`` = 0.02 s, independent of the grip force,
#: the friction coefficient, ``impratio``, the solver and the time step). 2 ms is the smallest
#: time constant MuJoCo allows at the 1 ms step (2 steps) and gives ``b`` 10 times larger; the
#: normal rows have :data:`GRIP_SOLREF`.
GRIP_SOLREFFRICTION = (0.002, 1.0)
#: Reference of the normal rows of the hand-instrument contacts (time constant [s], damping
#: ratio). With the worm drives locked (:mod:`trocar.sim.finger_hold`) the contacts are what is
#: left of the grasp's compliance: on teleoperated presses of 1 mm at 0.1 m/s^2 (the 49 ms
#: command-to-motion setting, x presses) MuJoCo's default 0.02 s let the shaft move 1.3-1.5 um at
#: the trocar point, 0.01 s 1.2-1.3 um, 0.005 s 0.9 um.
GRIP_SOLREF = (0.005, 1.0)
#: Impedance of the hand-instrument contacts (MuJoCo ``solimp``: d0, d_width, width [m], midpoint,
#: power).
GRIP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


#: Iterations of MuJoCo's noslip post-solve (friction rows without the soft model's regularising
#: creep). Measured on rp3b with a 2 mm grasp offset (seed 0): without it the grasp let go of
#: 8 um in 50 ms near the end of pivot_reverse and the RCM error peaked at 13.7 um (mean 0.28 um);
#: with 5 iterations, 0.63 um (mean 0.10 um), still 0.15 um instead of 0.27 um, for about 55 us
#: more per step.
NOSLIP_ITERATIONS = 5


def _grip_pairs(hand: ET.Element, tool: ET.Element) -> list[ET.Element]:
    """``<pair>`` elements between every hand geom and every geom of every instrument."""
    hand_geoms = [g.get("name", "") for g in hand.iterfind("worldbody//geom")]
    tool_geoms = [g.get("name", "") for g in tool.iterfind("worldbody//geom")]
    if not all(hand_geoms + tool_geoms):
        raise ValueError("every geom of bh282.xml and instrument.xml needs a name")
    pairs = []
    for name in INSTRUMENT_NAMES:
        for tool_geom in tool_geoms:
            for hand_geom in hand_geoms:
                pairs.append(
                    ET.Element(
                        "pair",
                        geom1=hand_geom,
                        geom2=name + tool_geom[len("instrument") :],
                        condim="4",
                        friction=_n(*GRIP_FRICTION),
                        solref=_n(*GRIP_SOLREF),
                        solreffriction=_n(*GRIP_SOLREFFRICTION),
                        solimp=_n(*GRIP_SOLIMP),
                    )
                )
    return pairs


def _missing_arm_excludes(contact: list[ET.Element]) -> list[ET.Element]:
    """Exclude elements for the pairs of :data:`ARM_EXCLUDES` that the arm model lacks."""
    present = {frozenset((c.get("body1"), c.get("body2"))) for c in contact if c.tag == "exclude"}
    return [
        ET.Element("exclude", body1=a, body2=b)
        for a, b in ARM_EXCLUDES
        if frozenset((a, b)) not in present
    ]


def _renamed(element: ET.Element, old: str, new: str) -> ET.Element:
    clone = copy.deepcopy(element)
    for node in clone.iter():
        name = node.get("name")
        if name is not None and name.startswith(old):
            node.set("name", new + name[len(old) :])
    return clone


def _add_code(body: ET.Element, asset: ET.Element, name: str) -> None:
    """Add an instrument's visual code band (:data:`trocar.robots.instrument.CODE_RGBA`).

    The band is the last geom of the body, visual only: group
    :data:`~trocar.robots.instrument.VISUAL_GROUP`, no contact (``contype = conaffinity = 0``)
    and density 0, so the body's mass and inertia are those of the plain instrument.
    """
    material = f"{name}_code"
    _el(asset, "material", name=material, rgba=_n(*instrument.CODE_RGBA[name]))
    half = instrument.CODE_HALF_SIZE
    centre = instrument.P_I_CODE - np.array([0.0, float(half[1]), 0.0])
    _el(
        body,
        "geom",
        name=f"{name}_code",
        type="box",
        pos=_n(*centre),
        size=_n(*half),
        material=material,
        group=str(instrument.VISUAL_GROUP),
        contype="0",
        conaffinity="0",
        density="0",
    )


def mjcf() -> str:
    """Return the MJCF text of the operating-room scene (``assets/scene.xml``).

    The arm (``iiwa14.xml``), the hand (``bh282.xml``) and the instrument (``instrument.xml``) are
    copied element by element, attribute strings untouched, so the scene's arm, hand and
    instruments are exactly the standalone models (MuJoCo's ``attach`` cannot mount a model on a
    body of another attached model, and ``MjSpec.to_xml`` rounds numbers to 6 digits). Run
    ``python -m trocar.robots.scene`` after changing any of the four models; a test checks that
    the file is current.

    Returns:
        The XML document.
    """
    arm = ET.parse(asset_path("iiwa14")).getroot()
    hand = ET.parse(asset_path("bh282")).getroot()
    tool = ET.parse(asset_path("instrument")).getroot()
    models = (arm, hand, tool)
    root = ET.Element("mujoco", model="trocar_or")
    _el(root, "compiler", angle="radian", autolimits="true")
    _el(
        root,
        "option",
        timestep="0.001",
        integrator="implicitfast",
        cone="elliptic",
        impratio="10",
        noslip_iterations=str(NOSLIP_ITERATIONS),
    )
    visual = _el(root, "visual")
    _el(visual, "global", offwidth=str(bh282.IMAGE_SIZE[0]), offheight=str(bh282.IMAGE_SIZE[1]))
    _el(visual, "quality", shadowsize="4096")
    _el(root, "statistic", center="0 -0.3 1.1", extent="1.8")
    default = _el(root, "default")
    asset = _el(root, "asset")
    for model in models:
        for section, target in (("default", default), ("asset", asset)):
            target.extend(_children(model, section))
    _el(
        asset,
        "texture",
        name="scene_grid",
        type="2d",
        builtin="checker",
        width="512",
        height="512",
        rgb1="0.42 0.42 0.42",
        rgb2="0.36 0.36 0.36",
    )
    _el(asset, "material", name="scene_floor", texture="scene_grid", texrepeat="8 8")
    _el(asset, "material", name="scene_pedestal", rgba="0.3 0.3 0.32 1")
    _el(asset, "material", name="scene_table", rgba="0.62 0.55 0.45 1")
    _el(asset, "material", name="scene_phantom", rgba="0.2 0.72 0.25 1")

    world = _el(root, "worldbody")
    _static_world(world)
    base = _el(world, "frame", name="robot_base", pos=_n(*X_WB[:3, 3]))
    base.extend(_children(arm, "worldbody"))
    link7 = base.find(".//body[@name='iiwa_link_7']")
    flange = base.find(".//site[@name='flange']")
    if link7 is None or flange is None:
        raise ValueError("iiwa14.xml has no body iiwa_link_7 with a site flange")
    mount = _el(link7, "frame", name="hand_mount")
    for key in ("pos", "quat"):
        if key in flange.attrib:
            mount.set(key, flange.attrib[key])
    mount.extend(_children(hand, "worldbody"))
    tool_body = tool.find("worldbody/body")
    if tool_body is None:
        raise ValueError("instrument.xml has no body")
    for name, X in zip(INSTRUMENT_NAMES, X_WI, strict=True):
        clone = _renamed(tool_body, "instrument", name)
        clone.set("pos", _n(*X[:3, 3]))
        clone.set("quat", _n(*_quat_x(np.pi / 2)))
        _add_code(clone, asset, name)
        world.append(clone)
    for section in ("contact", "equality", "tendon", "actuator", "sensor"):
        children = [child for model in models for child in _children(model, section)]
        if section == "contact":
            children += _missing_arm_excludes(children) + _grip_pairs(hand, tool)
        if children:
            _el(root, section).extend(children)
    ET.indent(root, space="  ")
    header = (
        "<!--\n  Operating-room scene. GENERATED by `python -m trocar.robots.scene` from\n"
        "  trocar/robots/scene.py and the iiwa14, bh282 and instrument assets. Do not edit.\n-->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"


if __name__ == "__main__":
    (Path(__file__).parent / "assets" / "scene.xml").write_text(mjcf())
