"""Write src/trocar/robots/assets/iiwa14.xml from the constants in trocar.robots.iiwa14."""
import numpy as np
from trocar.robots import iiwa14 as K

def rotx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1,0,0],[0,c,-s],[0,s,c]])

# frames at q=0 in base
R = np.eye(3); p = np.zeros(3); frames = []
for i in range(7):
    A = rotx(K.DH_ALPHA[i])
    p = p + R @ A @ np.array([0,0,K.DH_D[i]])
    R = R @ A
    frames.append((R.copy(), p.copy()))

def f(v): return " ".join(repr(round(float(x), 12)).removesuffix(".0") if abs(x) > 1e-15 else "0" for x in v)

segs = [ (0.16, 0.36, 0.075), (0.36, 0.58, 0.07), (0.58, 0.78, 0.065), (0.78, 0.98, 0.065), (0.98, 1.18, 0.06), None, (1.18, 1.29, 0.045)]
colors = ["orange","grey","orange","grey","orange","grey","dark"]
armature = [0.10, 0.10, 0.05, 0.05, 0.02, 0.01, 0.01]
damping  = [0.5, 0.5, 0.3, 0.3, 0.1, 0.05, 0.05]
out = []
ind = "  "
depth = 3
body_lines = []
for i in range(7):
    Ri, pi_ = frames[i]
    a = K.DH_ALPHA[i]; d = K.DH_D[i]
    pos = rotx(a) @ np.array([0,0,d])
    quat = [np.cos(a/2), np.sin(a/2), 0, 0]
    com = Ri.T @ (K.LINK_COM_B[i] - pi_)
    I = Ri.T @ np.diag(K.LINK_INERTIA_B[i]) @ Ri
    full = [I[0,0], I[1,1], I[2,2], I[0,1], I[0,2], I[1,2]]
    sp = ind * (depth + i)
    rot = '' if a == 0 else f' axisangle="1 0 0 {float(a)!r}"'
    body_lines.append(f'{sp}<body name="iiwa_link_{i+1}" pos="{f(pos)}"{rot}>')
    body_lines.append(f'{sp}  <inertial pos="{f(com)}" mass="{K.LINK_MASS[i]:g}" fullinertia="{f(full)}"/>')
    body_lines.append(f'{sp}  <joint name="iiwa_joint_{i+1}" range="{float(K.Q_MIN[i])!r} {float(K.Q_MAX[i])!r}" armature="{armature[i]}" damping="{damping[i]}"/>')
    if segs[i] is None:
        body_lines.append(f'{sp}  <geom name="iiwa_link_{i+1}_geom" type="sphere" size="0.065" material="{colors[i]}"/>')
    else:
        z0, z1, r = segs[i]
        a0 = Ri.T @ (np.array([0,0,z0]) - pi_); a1 = Ri.T @ (np.array([0,0,z1]) - pi_)
        t = "capsule" if i < 6 else "cylinder"
        body_lines.append(f'{sp}  <geom name="iiwa_link_{i+1}_geom" type="{t}" fromto="{f(a0)} {f(a1)}" size="{r}" material="{colors[i]}"/>')
    if i == 6:
        body_lines.append(f'{sp}  <geom name="iiwa_flange_geom" type="cylinder" pos="0 0 0.121" size="0.035 0.005" material="grey"/>')
        body_lines.append(f'{sp}  <site name="flange" pos="0 0 {K.D_WF}" size="0.01" rgba="1 0 0 0.5"/>')
for i in reversed(range(7)):
    body_lines.append(ind * (depth + i) + "</body>")

motors = "\n".join(f'    <motor name="iiwa_motor_{i+1}" joint="iiwa_joint_{i+1}" ctrlrange="{-K.TAU_MAX[i]:g} {K.TAU_MAX[i]:g}"/>' for i in range(7))
xml = f'''<!--
  KUKA LBR iiwa 14 R820, primitive geometry.

  Kinematic tree: modified (Craig) DH of REFERENCE section 1, a = 0,
  T_(i-1,i) = RotX(alpha_(i-1)) TransZ(d_i) RotZ(q_i); body iiwa_link_i is DH frame i, so each
  body's pos is RotX(alpha_(i-1)) (0, 0, d_i) and its quat is RotX(alpha_(i-1)). The site `flange`
  is the mechanical flange, 0.126 m along z7 from the wrist centre.
  Inertial data: identified masses and centres of mass (given in the base frame at q = 0 and
  expressed here in each link frame); principal inertias along the base axes at q = 0, rotated into
  the link frames. Joint limits, torque limits (motor ctrlrange) from the data sheet. Damping
  [N m s/rad] and armature [kg m^2] (reflected rotor inertia) are plausible values for harmonic
  drives of this size, larger on the big proximal drives.
  This file is generated from trocar.robots.iiwa14 constants; tests check it against them.
-->
<mujoco model="iiwa14">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <default class="iiwa">
      <joint axis="0 0 1" limited="true"/>
      <geom contype="1" conaffinity="1" group="1" density="0"/>
    </default>
  </default>
  <asset>
    <material name="orange" rgba="0.93 0.45 0.10 1"/>
    <material name="grey" rgba="0.75 0.75 0.78 1"/>
    <material name="dark" rgba="0.25 0.25 0.28 1"/>
  </asset>
  <worldbody>
    <body name="iiwa_base" childclass="iiwa">
      <inertial pos="0 0 0.07" mass="5.0" diaginertia="0.05 0.06 0.03"/>
      <geom name="iiwa_base_geom" type="cylinder" fromto="0 0 0 0 0 0.1575" size="0.11" material="grey"/>
''' + "\n".join(body_lines) + f'''
    </body>
  </worldbody>
  <actuator>
{motors}
  </actuator>
</mujoco>
'''
from pathlib import Path
Path(__file__).resolve().parents[1].joinpath("src/trocar/robots/assets/iiwa14.xml").write_text(xml)
