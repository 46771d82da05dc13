<!--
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
      <body name="iiwa_link_1" pos="0 0 0.36">
        <inertial pos="0 -0.014 -0.1055" mass="6.404" fullinertia="0.069 0.071 0.02 0 0 0"/>
        <joint name="iiwa_joint_1" range="-2.9670597283903604 2.9670597283903604" armature="0.1" damping="0.5"/>
        <geom name="iiwa_link_1_geom" type="capsule" fromto="0 0 -0.2 0 0 0" size="0.075" material="orange"/>
        <body name="iiwa_link_2" pos="0 0 0" axisangle="1 0 0 -1.5707963267948966">
          <inertial pos="0 -0.064 0.003" mass="7.89" fullinertia="0.08 0.01 0.08 0 0 0"/>
          <joint name="iiwa_joint_2" range="-2.0943951023931953 2.0943951023931953" armature="0.1" damping="0.5"/>
          <geom name="iiwa_link_2_geom" type="capsule" fromto="0 0 0 0 -0.22 0" size="0.07" material="grey"/>
          <body name="iiwa_link_3" pos="0 -0.42 0" axisangle="1 0 0 1.5707963267948966">
            <inertial pos="0 0.019 -0.0895" mass="2.54" fullinertia="0.02 0.02 0.006 0 0 0"/>
            <joint name="iiwa_joint_3" range="-2.9670597283903604 2.9670597283903604" armature="0.05" damping="0.3"/>
            <geom name="iiwa_link_3_geom" type="capsule" fromto="0 0 -0.2 0 0 0" size="0.065" material="orange"/>
            <body name="iiwa_link_4" pos="0 0 0" axisangle="1 0 0 1.5707963267948966">
              <inertial pos="0 0.086 0.009" mass="4.82" fullinertia="0.04 0.01 0.03 0 0 0"/>
              <joint name="iiwa_joint_4" range="-2.0943951023931953 2.0943951023931953" armature="0.05" damping="0.3"/>
              <geom name="iiwa_link_4_geom" type="capsule" fromto="0 0 0 0 0.2 0" size="0.065" material="grey"/>
              <body name="iiwa_link_5" pos="0 0.4 0" axisangle="1 0 0 -1.5707963267948966">
                <inertial pos="0 -0.013 -0.1215" mass="1.76" fullinertia="0.01 0.01 0.01 0 0 0"/>
                <joint name="iiwa_joint_5" range="-2.9670597283903604 2.9670597283903604" armature="0.02" damping="0.1"/>
                <geom name="iiwa_link_5_geom" type="capsule" fromto="0 0 -0.2 0 0 0" size="0.06" material="orange"/>
                <body name="iiwa_link_6" pos="0 0 0" axisangle="1 0 0 -1.5707963267948966">
                  <inertial pos="0 -0.016 -0.002" mass="2.5" fullinertia="0.007 0.005 0.006 0 0 0"/>
                  <joint name="iiwa_joint_6" range="-2.0943951023931953 2.0943951023931953" armature="0.01" damping="0.05"/>
                  <geom name="iiwa_link_6_geom" type="sphere" size="0.065" material="grey"/>
                  <body name="iiwa_link_7" pos="0 0 0" axisangle="1 0 0 1.5707963267948966">
                    <inertial pos="0 0 0.0906" mass="0.42" fullinertia="0.0003 0.0003 0.0005 0 0 0"/>
                    <joint name="iiwa_joint_7" range="-3.0543261909900767 3.0543261909900767" armature="0.01" damping="0.05"/>
                    <geom name="iiwa_link_7_geom" type="cylinder" fromto="0 0 0 0 0 0.11" size="0.045" material="dark"/>
                    <geom name="iiwa_flange_geom" type="cylinder" pos="0 0 0.121" size="0.035 0.005" material="grey"/>
                    <site name="flange" pos="0 0 0.126" size="0.01" rgba="1 0 0 0.5"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="iiwa_motor_1" joint="iiwa_joint_1" ctrlrange="-320 320"/>
    <motor name="iiwa_motor_2" joint="iiwa_joint_2" ctrlrange="-320 320"/>
    <motor name="iiwa_motor_3" joint="iiwa_joint_3" ctrlrange="-176 176"/>
    <motor name="iiwa_motor_4" joint="iiwa_joint_4" ctrlrange="-176 176"/>
    <motor name="iiwa_motor_5" joint="iiwa_joint_5" ctrlrange="-110 110"/>
    <motor name="iiwa_motor_6" joint="iiwa_joint_6" ctrlrange="-40 40"/>
    <motor name="iiwa_motor_7" joint="iiwa_joint_7" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
