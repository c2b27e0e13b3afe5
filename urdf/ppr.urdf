<?xml version="1.0"?>
<!--
  PPR robot of the paper's task: two active prismatic joints (x, y) in the
  horizontal plane and a passive revolute joint (theta, effort="0") about z.
  Numbers equal config/ppr.yaml (robot.* and limits.*). Units: m, kg, rad, N.
  The passive link is a uniform bar: l3 = 1 m, m3 = 1 kg, centre of mass
  d = 0.5 m from the axis, I3 = m3 l3^2 / 12 about it (K = I/(m d) + d = 2/3 m).
-->
<robot name="ppr">
  <link name="base_link"/>

  <link name="x_carriage">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <geometry><box size="0.2 0.1 0.05"/></geometry>
    </visual>
  </link>

  <link name="y_carriage">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <geometry><box size="0.1 0.2 0.05"/></geometry>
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

  <joint name="x" type="prismatic">
    <parent link="base_link"/>
    <child link="x_carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="3.0" velocity="4.0" effort="60.0"/>
  </joint>

  <joint name="y" type="prismatic">
    <parent link="x_carriage"/>
    <child link="y_carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="3.0" velocity="4.0" effort="60.0"/>
  </joint>

  <joint name="theta" type="continuous">
    <parent link="y_carriage"/>
    <child link="passive_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.0" velocity="1000.0"/>
  </joint>
</robot>
