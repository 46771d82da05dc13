"""Constants of the KUKA LBR iiwa 14 R820 (the KUKA data sheet and the paper).

Kinematics use the modified (Craig) Denavit-Hartenberg convention with all link lengths a = 0:
``T_{i-1,i} = RotX(alpha_{i-1}) TransZ(d_i) RotZ(q_i)``. DH frame 7 sits at the wrist centre; the
mechanical flange E is :data:`D_WF` further along z7. At q = 0 the arm points straight up and the
joint axes in the base frame are J1 +z, J2 +y, J3 +z, J4 -y, J5 +z, J6 +y, J7 +z.

Inertial data are the identified values of the KUKA data sheet: link masses, centres of mass in
the base frame at q = 0, and principal moments of inertia whose principal axes are taken along
the base-frame axes at q = 0 (the arm is vertical there, so each link's long axis is z).

One correction: the identified data list link 3 as (0.02, 0.02, 0.06) kg m^2, which violates the
triangle inequality of principal moments (0.02 + 0.02 < 0.06), so no rigid body has it and MuJoCo
rejects it. We keep the two transverse moments and use 0.006 kg m^2 about the long axis, the value
of a solid cylinder of the link's mass and radius (m r^2 / 2 = 2.54 * 0.065^2 / 2 = 0.0054).
"""

from __future__ import annotations

import numpy as np

from trocar.geometry.arrays import frozen

N_JOINTS = 7

#: Modified DH twist alpha_{i-1} of joint i [rad].
DH_ALPHA = frozen([0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2])
#: Modified DH offset d_i of joint i [m].
DH_D = frozen([0.360, 0.0, 0.420, 0.0, 0.400, 0.0, 0.0])

#: Base to shoulder (J2 axis) [m].
D_BS = 0.360
#: Shoulder to elbow (J4 axis) [m].
D_SE = 0.420
#: Elbow to wrist centre (J6 axis) [m].
D_EW = 0.400
#: Wrist centre to mechanical flange [m].
D_WF = 0.126

#: Joint position limits [rad].
Q_MAX = frozen(np.deg2rad([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0]))
Q_MIN = frozen(-Q_MAX)
#: Joint speed limits [rad/s].
QD_MAX = frozen(np.deg2rad([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0]))
#: Joint torque limits [N m].
TAU_MAX = frozen([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])

#: Identified link masses, links 1..7 [kg].
LINK_MASS = frozen([6.404, 7.890, 2.540, 4.820, 1.760, 2.500, 0.420])
#: Centres of mass of links 1..7 in the base frame at q = 0 [m].
LINK_COM_B = frozen(
    [
        [0.0, -0.014, 0.2545],
        [0.0, 0.003, 0.424],
        [0.0, 0.019, 0.6905],
        [0.0, -0.009, 0.866],
        [0.0, -0.013, 1.0585],
        [0.0, -0.002, 1.196],
        [0.0, 0.0, 1.2706],
    ]
)
#: Principal moments of inertia of links 1..7 about base-frame axes at q = 0 [kg m^2].
LINK_INERTIA_B = frozen(
    [
        [0.069, 0.071, 0.020],
        [0.08, 0.08, 0.01],
        [0.02, 0.02, 0.006],  # listed: 0.06 about z, physically impossible (see above)
        [0.04, 0.03, 0.01],
        [0.01, 0.01, 0.01],
        [0.007, 0.006, 0.005],
        [0.0003, 0.0003, 0.0005],
    ]
)

#: Joint names in the MJCF model, in kinematic order.
JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, N_JOINTS + 1))
#: Name of the flange site in the MJCF model.
FLANGE_SITE = "flange"
