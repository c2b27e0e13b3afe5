<?xml version="1.0"?>
<!--
  RRR arm with a passive third joint (De Luca and Oriolo's 2R + passive link)
  in the horizontal plane. Uniform bars: centre of mass at mid-length and
  izz = m a^2 / 12 about it.
    link 1: 1.0 m, 2.0 kg, joint q1 at the origin, q1 = its angle from x;
    link 2: 1.0 m, 1.5 kg, q2 = its angle relative to link 1 (branch q2 > 0);
    passive link: 1.0 m, 1.0 kg, d = 0.5 m, I3 = 1/12 kg m^2 (K = 2/3 m).
  Limits: |tau1| <= 10 N m, |tau2| <= 5 N m, |qd| <= 3 rad/s,
  q2 in [0.05, pi - 0.05]. Acceleration limits are parameters
  (limits.joint_acceleration in config/rrr.yaml). Units: m, kg, rad, N m.
-->
<robot name="rrr">
  <link name="base_link"/>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.16666666666666666" iyz="0"
               izz="0.16666666666666666"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.05 0.05"/></geometry>
    </visual>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.125" iyz="0" izz="0.125"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.04 0.04"/></geometry>
    </visual>
  </link>

  <link name="passive_link">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.08333333333333333" iyz="0"
               izz="0.08333333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.03 0.03"/></geometry>
    </visual>
  </link>

  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0"
           effort="10.0"/>
  </joint>

  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.05" upper="3.091592653589793" velocity="3.0" effort="5.0"/>
  </joint>

  <joint name="theta" type="continuous">
    <parent link="link2"/>
    <child link="passive_link"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.0" velocity="1000.0"/>
  </joint>
</robot>
