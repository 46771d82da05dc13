"""Constants of the Barrett BH8-282 hand (Barrett's data sheet) and the writer of its MJCF.

Frames
    E is the iiwa flange, H the palm. H sits :data:`X_EH` from E (a 10 mm adapter plate along the
    flange z, no rotation); its origin is the centre of the palm's mounting face, z points out of
    the grasping face (the side the fingers close toward), x joins the spread axes of fingers 1
    and 2 (finger 1 on -x, finger 2 on +x) and y points from finger 3 toward fingers 1 and 2.
    The palm is the box [-0.0445, 0.0445]^2 x [0, 0.06] in H; its grasping face is z = 0.06.

Fingers
    Finger k has a finger base frame K_k (:data:`X_HK`) with its origin on the finger's spread axis
    at the height of the proximal joint axis (z = 0.0252 + 0.0339 in H), z = z_H, and x pointing
    from the spread axis to the proximal joint at zero spread (fingers 1 and 2: +y_H; finger 3:
    -y_H). In K the joint angles (phi1, phi2, phi3) = (spread, proximal, distal) place the
    fingertip at ``R_z(phi1) (r, 0, z)`` with ``r = L1 + L2 cos phi2 + L3 cos(phi2 + phi3 + beta)``
    and ``z = L2 sin phi2 + L3 sin(phi2 + phi3 + beta)``, beta = 2 pi / 9 the fixed bend of the
    distal link (see :mod:`trocar.kinematics.barrett`). phi2 = 0 is the fully open finger lying
    flat, pointing radially out; closing raises it toward +z_H and over the palm. phi1 rotates about
    +z_K: finger 1 spreads over [0, pi], finger 2 over [-pi, 0] (its joint is the mirror image,
    held at -phi1 of finger 1 by a joint equality), finger 3 has no spread joint (phi1 = 0).

Actuation (4 actuators, the real hand's 4 motors)
    ``bh_spread``: a position servo on the fixed tendon (q_f1_spread - q_f2_spread) / 2, which
    equals the spread angle of finger 1 while the mirror equality holds.
    ``bh_fk_flex`` (k = 1, 2, 3): a position servo on the fixed tendon t = 3/4 (q_prox + q_dist).
    A second fixed tendon u = q_dist - q_prox / 3 carries a linear spring (the coupling), so in free
    motion u = 0: q_dist = q_prox / 3 and t = q_prox, i.e. the control is the proximal angle. When
    the proximal link is blocked, the servo keeps pulling the flex tendon; the spring yields and
    the distal link keeps closing, to u = 3 F / (4 k) for a tendon force F (the TorqueSwitch of the
    real hand, with its breakaway replaced by the compliance 1 / k).

Tactile cells (96 MuJoCo ``touch`` sensors, order of :data:`TACTILE_SENSORS`)
    24 per finger on the inner (closing) face of the distal link, 8 rows along the link x 3
    columns across it; cell ``tactile_fk_{3 * row + col:02d}``, row 0 nearest the distal joint,
    row 7 at the tip, column 0 on the -y side of the distal link frame. The tip row and the side
    columns reach :data:`FINGER_PAD_MARGIN` beyond the link's tip and sides, so that contacts on
    its edges and corners are counted. Then 24 on the palm's
    grasping face, 4 rows (along y_H) x 6 columns (along x_H); cell ``tactile_palm_{6 * row +
    col:02d}``, row 0 at -y_H, column 0 at -x_H. The cells tile each pad without gaps, so a load
    resting on the pad is read in full. Values are normal forces [N] (the real hand reports
    pressure in N/cm^2: divide by :data:`TACTILE_CELL_AREA`).

Cameras
    ``stereo_left`` and ``stereo_right`` look along +z_H from the palm face, 0.04 m apart along
    x_H (left at -x_H), 1280 x 720 with fx = fy = 762.7 px (80 deg horizontal field of view). In
    OpenCV convention their frames C have x_C = x_H, y_C = y_H, z_C = z_H.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trocar.geometry.arrays import FloatArray, frozen

N_FINGERS = 3

#: Knuckle (spread axis to proximal joint), proximal and distal link lengths L1, L2, L3 [m].
LINK_LENGTHS = frozen([0.050, 0.070, 0.058])
#: Fixed bend of the distal link [rad] (40 deg).
DISTAL_BEND = 2.0 * np.pi / 9.0
#: Height of the knuckle frames and offset of the proximal joint above them [m].
KNUCKLE_HEIGHT = 0.0252
PROXIMAL_JOINT_HEIGHT = 0.0339
#: Spread axes of fingers 1, 2, 3 in the palm frame (x, y) [m].
SPREAD_AXES_XY = frozen([[-0.025, 0.0], [0.025, 0.0], [0.0, 0.0]])
#: Direction of each knuckle at zero spread, angle of x_K about z_H from x_H [rad].
KNUCKLE_YAW = frozen([np.pi / 2, np.pi / 2, -np.pi / 2])

#: Joint ranges [rad] (spread is per finger, in its own base frame: see the module docstring).
SPREAD_RANGE = frozen([0.0, np.pi])
PROXIMAL_RANGE = frozen([0.0, np.deg2rad(140.0)])
DISTAL_RANGE = frozen([0.0, np.deg2rad(48.0)])
#: phi1 range of fingers 1, 2, 3 in their base frames [rad].
FINGER_SPREAD_RANGES = frozen([[0.0, np.pi], [-np.pi, 0.0], [0.0, 0.0]])
#: Distal motion per unit of proximal motion in free motion.
DISTAL_RATIO = 1.0 / 3.0

#: Palm box size (x, y, z) [m] and the height of its grasping face in H [m].
PALM_SIZE = frozen([0.089, 0.089, 0.06])
PALM_FACE_Z = 0.06
#: Thickness of the adapter plate between flange and palm [m].
ADAPTER_LENGTH = 0.010

#: Pose of the palm frame H in the flange frame E (4x4 homogeneous, [m]): the hand is mounted on
#: the flange through a 10 mm adapter plate, palm z = flange z, no rotation about it.
X_EH = frozen(
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, ADAPTER_LENGTH],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def _finger_base_poses() -> FloatArray:
    poses = np.zeros((N_FINGERS, 4, 4))
    for k in range(N_FINGERS):
        c, s = np.cos(KNUCKLE_YAW[k]), np.sin(KNUCKLE_YAW[k])
        poses[k, :3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        poses[k, :3, 3] = [*SPREAD_AXES_XY[k], KNUCKLE_HEIGHT + PROXIMAL_JOINT_HEIGHT]
        poses[k, 3, 3] = 1.0
    return poses


#: Poses X_HK of the finger base frames K_1..K_3 in the palm frame, shape (3, 4, 4) [m].
X_HK = frozen(_finger_base_poses())

#: Masses [kg]: adapter, palm, and per finger knuckle, proximal and distal link (total 1.005).
MASS_ADAPTER = 0.05
MASS_PALM = 0.55
MASS_KNUCKLE = 0.03
MASS_PROXIMAL = 0.07
MASS_DISTAL = 0.035
TOTAL_MASS = MASS_ADAPTER + MASS_PALM + N_FINGERS * (MASS_KNUCKLE + MASS_PROXIMAL + MASS_DISTAL)

#: Coupling spring stiffness [N m/rad] and servo gains of the flex and spread actuators. The flex
#: servo gives the proximal joint 0.75^2 kp = 56 N m/rad and 0.75^2 kv = 0.34 N m s/rad, about
#: critical damping for its 6e-4 kg m^2 (links and armature): a 20 ms period, stiff at 1 ms steps.
COUPLING_STIFFNESS = 3.0
#: The worm drives' hold (:mod:`trocar.sim.finger_hold`): after HOLD_TIME [s] with the same target
#: and the servo below its force limit, a motor's drive locks where it is: its tendon (the flex
#: tendon, or the spread tendon) and, for a flex drive, its finger's coupling are held at their
#: lengths by equality constraints (``bh_<drive>_lock``, ``bh_<finger>_coupling_lock``) of
#: MuJoCo's soft-constraint parameters LOCK_SOLREF and LOCK_SOLIMP: a worm gear that cannot be
#: back-driven and a TorqueSwitch that holds its ratio, with the stiffness of a stiff structure
#: (time constant 2 ms, the shortest MuJoCo keeps stable at the 1 ms step). Measured on
#: teleoperated presses of 1 mm at 0.1 m/s^2 (the 49 ms command-to-motion setting): the
#: instrument moved 4.6-6.7 um in the hand with the servo and coupling held by stiffer gains,
#: 0.4-1.1 um with the fingers locked. The spread's gear train that mirrors finger 2 on finger 1
#: (``bh_spread_mirror``) is a constraint of the same stiffness: with MuJoCo's default (20 ms)
#: both spread joints turned by 8 urad on those presses, the spread locked or not.
LOCK_SOLREF = (0.002, 1.0)
LOCK_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
HOLD_TIME = 0.1
#: The lock lets go (like the TorqueSwitch's clutch under an overload) when it carries more than
#: its drive could: along a drive's tendon more than the servo's force limit (FLEX_FORCE_MAX,
#: SPREAD_FORCE_MAX), on a coupling more than COUPLING_BREAKAWAY, the torque the flex drive puts
#: on the distal link at its force limit (0.75 FLEX_FORCE_MAX); it locks again after HOLD_TIME.
#: Measured on rp3b (ground-truth pick, seeds 3 and 6): the locks carry up to 0.24 N and 0.12 N m
#: while the tool pivots; a release at 0.3 N or 0.1 N m let a finger go in the middle of the
#: pivot (the shaft 0.1 mm off the port). On the 20 N push of ``trocar bench faults`` (seeds 1
#: and 4) the grasp that held drove the shaft against the wall less (1.45 and 1.28 N) than the
#: one that let go at 0.3 N and 0.1 N m (1.88 and 1.59 N).
FLEX_KP = 100.0
FLEX_KV = 0.6
FLEX_FORCE_MAX = 2.5
SPREAD_KP = 20.0
SPREAD_KV = 0.3
SPREAD_FORCE_MAX = 5.0
COUPLING_BREAKAWAY = 0.75 * FLEX_FORCE_MAX

#: Tactile grids: (rows, columns) on each finger pad and on the palm.
FINGER_PAD_GRID = (8, 3)
PALM_PAD_GRID = (4, 6)
#: Extent of the finger pad along the distal link, from the distal joint [m].
FINGER_PAD_SPAN = (0.010, 0.058)
#: How far the pad's cells reach beyond the distal link's tip and sides [m]: a touch sensor counts
#: the contacts whose point lies inside its site, and a fingertip corner contact lies on the edge.
FINGER_PAD_MARGIN = 0.001
#: Finger link widths (across the link) and thicknesses of proximal and distal links [m].
FINGER_WIDTH = 0.019
PROXIMAL_THICKNESS = 0.016
DISTAL_THICKNESS = 0.014
#: Extent of the palm pad in x and y (centred on the face) [m].
PALM_PAD_SIZE = (0.084, 0.080)
#: Area of one cell [m^2]: finger cells, palm cells.
TACTILE_CELL_AREA = frozen(
    [
        (FINGER_PAD_SPAN[1] - FINGER_PAD_SPAN[0]) / FINGER_PAD_GRID[0] * FINGER_WIDTH / 3,
        PALM_PAD_SIZE[0] / PALM_PAD_GRID[1] * PALM_PAD_SIZE[1] / PALM_PAD_GRID[0],
    ]
)

#: Stereo baseline [m], image size [px] and focal length [px].
STEREO_BASELINE = 0.04
IMAGE_SIZE = (1280, 720)
FOCAL_PX = 762.7
#: MuJoCo's vertical field of view of the stereo cameras [deg].
FOVY_DEG = float(np.rad2deg(2.0 * np.arctan(IMAGE_SIZE[1] / 2 / FOCAL_PX)))
#: Height of the grasp centre in H: centre of a 50 mm thick object resting on the palm [m].
GRASP_CENTER_Z = PALM_FACE_Z + 0.025

FINGERS = ("f1", "f2", "f3")
MOUNT_BODY = "bh_mount"
PALM_BODY = "bh_palm"
SPREAD_JOINTS = ("bh_f1_spread", "bh_f2_spread")
PROXIMAL_JOINTS = tuple(f"bh_{f}_proximal" for f in FINGERS)
DISTAL_JOINTS = tuple(f"bh_{f}_distal" for f in FINGERS)
#: The 8 joints, in the order of the kinematic tree.
JOINT_NAMES = (
    "bh_f1_spread",
    "bh_f1_proximal",
    "bh_f1_distal",
    "bh_f2_spread",
    "bh_f2_proximal",
    "bh_f2_distal",
    "bh_f3_proximal",
    "bh_f3_distal",
)
#: The 4 actuators: spread (rad of finger 1), then the flex of fingers 1..3 (proximal rad).
ACTUATOR_NAMES = ("bh_spread", "bh_f1_flex", "bh_f2_flex", "bh_f3_flex")
FINGERTIP_SITES = tuple(f"bh_{f}_tip" for f in FINGERS)
PALM_CENTER_SITE = "palm_center"
GRASP_CENTER_SITE = "grasp_center"
STEREO_CAMERAS = ("stereo_left", "stereo_right")
N_TACTILE_PER_PAD = 24
#: Touch sensor (and site) names: fingers 1, 2, 3, then the palm, 24 each.
TACTILE_SENSORS = tuple(
    f"tactile_{pad}_{i:02d}" for pad in (*FINGERS, "palm") for i in range(N_TACTILE_PER_PAD)
)
#: The worm drives' locks (:mod:`trocar.sim.finger_hold`): per drive, in ACTUATOR_NAMES order, the
#: equality constraint that holds its tendon and, for a flex drive, the one that holds its
#: finger's coupling, as (constraint, tendon) pairs.
LOCKS = (
    ("bh_spread_lock", "bh_spread_tendon"),
    *(
        pair
        for f in FINGERS
        for pair in (
            (f"bh_{f}_flex_lock", f"bh_{f}_flex_tendon"),
            (f"bh_{f}_coupling_lock", f"bh_{f}_coupling"),
        )
    ),
)


def format_numbers(*values: float) -> str:
    """Format numbers for an MJCF attribute: space-separated, exact to 1e-15, no float noise.

    Args:
        *values: The numbers.

    Returns:
        For example ``"0.05 0 -1.25"``.
    """
    out = []
    for v in values:
        r = round(float(v), 15) + 0.0
        out.append(repr(r).removesuffix(".0"))
    return " ".join(out)


_n = format_numbers


def _finger_xml(k: int) -> str:
    name = FINGERS[k]
    L1, L2, L3 = (float(v) for v in LINK_LENGTHS)
    beta = DISTAL_BEND
    x, y = (float(v) for v in SPREAD_AXES_XY[k])
    yaw = float(KNUCKLE_YAW[k])
    quat = _n(np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
    w = FINGER_WIDTH / 2
    if k < 2:
        lo, hi = (float(v) for v in FINGER_SPREAD_RANGES[k])
        spread = (
            f'<joint name="bh_{name}_spread" axis="0 0 1" range="{_n(lo, hi)}" '
            f'damping="0.05" armature="0.0005"/>'
        )
    else:
        spread = ""
    cells = []
    rows, cols = FINGER_PAD_GRID
    m = FINGER_PAD_MARGIN
    s_edges = np.linspace(*FINGER_PAD_SPAN, rows + 1) + np.r_[np.zeros(rows), m]
    v_edges = np.linspace(-w, w, cols + 1) + np.r_[-m, np.zeros(cols - 1), m]
    t = DISTAL_THICKNESS / 2
    for row in range(rows):
        for col in range(cols):
            s = (s_edges[row] + s_edges[row + 1]) / 2
            v = (v_edges[col] + v_edges[col + 1]) / 2
            ds, dw = s_edges[row + 1] - s_edges[row], v_edges[col + 1] - v_edges[col]
            # Cell centre on the inner face (local +z of the bent distal box).
            px = s * np.cos(beta) - t * np.sin(beta)
            pz = s * np.sin(beta) + t * np.cos(beta)
            cells.append(
                f'<site name="tactile_{name}_{cols * row + col:02d}" class="bh_tactile" '
                f'pos="{_n(px, v, pz)}" quat="{_n(np.cos(beta / 2), 0, -np.sin(beta / 2), 0)}" '
                f'size="{_n(ds / 2, dw / 2, 0.002)}"/>'
            )
    cell_xml = "\n            ".join(cells)
    bend = _n(np.cos(beta / 2), 0, -np.sin(beta / 2), 0)
    return f"""
      <body name="bh_{name}_knuckle" pos="{_n(x, y, KNUCKLE_HEIGHT)}" quat="{quat}">
        {spread}
        <geom name="bh_{name}_knuckle_geom" type="box" pos="0.03 0 0.02" size="0.028 {_n(w)} 0.012"
              mass="{_n(MASS_KNUCKLE)}" material="bh_dark"/>
        <body name="bh_{name}_proximal" pos="{_n(L1, 0, PROXIMAL_JOINT_HEIGHT)}">
          <joint name="bh_{name}_proximal" axis="0 -1 0" range="{_n(*PROXIMAL_RANGE)}"
                 damping="0.01" armature="0.0002"/>
          <geom name="bh_{name}_proximal_geom" class="bh_finger" type="box" pos="{_n(L2 / 2)} 0 0"
                size="{_n(L2 / 2, w, PROXIMAL_THICKNESS / 2)}" mass="{_n(MASS_PROXIMAL)}"/>
          <body name="bh_{name}_distal" pos="{_n(L2)} 0 0">
            <joint name="bh_{name}_distal" axis="0 -1 0" range="{_n(*DISTAL_RANGE)}"
                   damping="0.005" armature="0.0001"/>
            <geom name="bh_{name}_distal_geom" class="bh_finger" type="box"
                  pos="{_n(L3 / 2 * np.cos(beta), 0, L3 / 2 * np.sin(beta))}" quat="{bend}"
                  size="{_n(L3 / 2, w, t)}" mass="{_n(MASS_DISTAL)}"/>
            <site name="bh_{name}_tip" pos="{_n(L3 * np.cos(beta), 0, L3 * np.sin(beta))}"
                  size="0.003" rgba="1 0 0 1"/>
            {cell_xml}
          </body>
        </body>
      </body>"""


def _palm_cells_xml() -> str:
    rows, cols = PALM_PAD_GRID
    sx, sy = PALM_PAD_SIZE
    dx, dy = sx / cols, sy / rows
    cells = []
    for row in range(rows):
        for col in range(cols):
            px = -sx / 2 + (col + 0.5) * dx
            py = -sy / 2 + (row + 0.5) * dy
            cells.append(
                f'<site name="tactile_palm_{cols * row + col:02d}" class="bh_tactile" '
                f'pos="{_n(px, py, PALM_FACE_Z)}" size="{_n(dx / 2, dy / 2, 0.002)}"/>'
            )
    return "\n      ".join(cells)


def mjcf() -> str:
    """Return the MJCF text of the standalone hand (``assets/bh282.xml``).

    The root body ``bh_mount`` is the flange frame E (fixed to the world in the standalone model);
    the scene places it on the iiwa ``flange`` site. Run ``python -m trocar.robots.bh282`` to
    rewrite the asset after changing a constant; a test checks that the file is current.

    Returns:
        The XML document.
    """
    half = PALM_SIZE / 2
    third = 1.0 / 3.0
    fingers = "".join(_finger_xml(k) for k in range(N_FINGERS))
    z_cam = PALM_FACE_Z + 0.001
    b2 = STEREO_BASELINE / 2
    res = f"{IMAGE_SIZE[0]} {IMAGE_SIZE[1]}"
    tendons = []
    actuators = [
        f'<position name="bh_spread" tendon="bh_spread_tendon" kp="{_n(SPREAD_KP)}" '
        f'kv="{_n(SPREAD_KV)}" ctrlrange="{_n(*SPREAD_RANGE)}" '
        f'forcerange="{_n(-SPREAD_FORCE_MAX, SPREAD_FORCE_MAX)}"/>'
    ]
    excludes = []
    for f in FINGERS:
        tendons.append(
            f'<fixed name="bh_{f}_flex_tendon">\n'
            f'      <joint joint="bh_{f}_proximal" coef="0.75"/>\n'
            f'      <joint joint="bh_{f}_distal" coef="0.75"/>\n'
            f"    </fixed>\n"
            f'    <fixed name="bh_{f}_coupling" stiffness="{_n(COUPLING_STIFFNESS)}" '
            f'damping="0.01" springlength="0">\n'
            f'      <joint joint="bh_{f}_proximal" coef="{_n(-third)}"/>\n'
            f'      <joint joint="bh_{f}_distal" coef="1"/>\n'
            f"    </fixed>"
        )
        actuators.append(
            f'<position name="bh_{f}_flex" tendon="bh_{f}_flex_tendon" kp="{_n(FLEX_KP)}" '
            f'kv="{_n(FLEX_KV)}" ctrlrange="{_n(*PROXIMAL_RANGE)}" '
            f'forcerange="{_n(-FLEX_FORCE_MAX, FLEX_FORCE_MAX)}"/>'
        )
        # Fixed-base hands weld the palm to the world, which disables MuJoCo's parent filter.
        excludes += [
            f'<exclude body1="bh_palm" body2="bh_{f}_knuckle"/>',
            f'<exclude body1="bh_palm" body2="bh_{f}_proximal"/>',
            f'<exclude body1="bh_{f}_knuckle" body2="bh_{f}_proximal"/>',
        ]
    sensors = "\n    ".join(f'<touch name="{s}" site="{s}"/>' for s in TACTILE_SENSORS)
    tendon_xml = "\n    ".join(tendons)
    actuator_xml = "\n    ".join(actuators)
    exclude_xml = "\n    ".join(excludes)
    lock = f'active="false" solref="{_n(*LOCK_SOLREF)}" solimp="{_n(*LOCK_SOLIMP)}"'
    locks_xml = "\n    ".join(
        f'<tendon name="{name}" tendon1="{tendon}" {lock}/>' for name, tendon in LOCKS
    )
    return f"""<!--
  Barrett BH8-282 hand, primitive geometry. GENERATED by `python -m trocar.robots.bh282` from the
  constants in trocar/robots/bh282.py, which document frames, couplings and tactile cells.
  Do not edit by hand.
-->
<mujoco model="bh282">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="{IMAGE_SIZE[0]}" offheight="{IMAGE_SIZE[1]}"/>
  </visual>
  <default>
    <default class="bh">
      <geom condim="4" friction="1 0.005 0.0001" material="bh_grey"/>
      <default class="bh_finger">
        <geom material="bh_finger"/>
      </default>
      <default class="bh_tactile">
        <site type="box" group="4" rgba="0.9 0.6 0.1 0.4"/>
      </default>
    </default>
  </default>
  <asset>
    <material name="bh_grey" rgba="0.55 0.55 0.58 1"/>
    <material name="bh_dark" rgba="0.18 0.18 0.2 1"/>
    <material name="bh_finger" rgba="0.3 0.3 0.33 1"/>
  </asset>
  <worldbody>
    <body name="bh_mount" childclass="bh">
      <geom name="bh_adapter_geom" type="cylinder" pos="0 0 {_n(ADAPTER_LENGTH / 2)}"
            size="0.04 {_n(ADAPTER_LENGTH / 2)}" mass="{_n(MASS_ADAPTER)}" material="bh_dark"/>
      <body name="bh_palm" pos="{_n(*X_EH[:3, 3])}">
      <geom name="bh_palm_geom" type="box" pos="0 0 {_n(half[2])}" size="{_n(*half)}"
            mass="{_n(MASS_PALM)}"/>
      <site name="palm_center" pos="0 0 {_n(PALM_FACE_Z)}" size="0.004" rgba="0 1 0 1"/>
      <site name="grasp_center" pos="0 0 {_n(GRASP_CENTER_Z)}" size="0.004" rgba="1 1 0 1"/>
      <camera name="stereo_left" pos="{_n(-b2, 0, z_cam)}" xyaxes="1 0 0 0 -1 0"
              fovy="{_n(FOVY_DEG)}" resolution="{res}"/>
      <camera name="stereo_right" pos="{_n(b2, 0, z_cam)}" xyaxes="1 0 0 0 -1 0"
              fovy="{_n(FOVY_DEG)}" resolution="{res}"/>
      {_palm_cells_xml()}{fingers}
      </body>
    </body>
  </worldbody>
  <contact>
    {exclude_xml}
  </contact>
  <equality>
    <joint name="bh_spread_mirror" joint1="bh_f2_spread" joint2="bh_f1_spread"
           polycoef="0 -1 0 0 0" solref="{_n(*LOCK_SOLREF)}" solimp="{_n(*LOCK_SOLIMP)}"/>
    {locks_xml}
  </equality>
  <tendon>
    <fixed name="bh_spread_tendon">
      <joint joint="bh_f1_spread" coef="0.5"/>
      <joint joint="bh_f2_spread" coef="-0.5"/>
    </fixed>
    {tendon_xml}
  </tendon>
  <actuator>
    {actuator_xml}
  </actuator>
  <sensor>
    {sensors}
  </sensor>
</mujoco>
"""


if __name__ == "__main__":
    (Path(__file__).parent / "assets" / "bh282.xml").write_text(mjcf())
