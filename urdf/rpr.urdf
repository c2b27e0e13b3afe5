<?xml version="1.0"?>
<!--
  RPR robot: a turret at the origin (active revolute q1, angle of the boom
  from x), a telescoping boom along it (active prismatic q2, the distance
  from the turret axis to the passive axis) and a passive link at the
  boom's tip, in the horizontal plane.
    turret: 2.0 kg, centre of mass on the axis, izz = 0.05 kg m^2,
            |q1'| <= 3 rad/s, |tau1| <= 20 N m;
    boom: 1.0 m, 1.5 kg uniform bar ending at the passive axis (centre of
          mass 0.5 m behind it, izz = 1.5 / 12 kg m^2), q2 in [0.3, 2.0] m,
          |q2'| <= 2 m/s, |f2| <= 30 N;
    passive link: the PPR's (1.0 m, 1.0 kg, d = 0.5 m, I3 = 1/12 kg m^2).
  The branch of positive extension has det J < 0 (robot.branch: -1).
  Units: m, kg, rad, N, N m.
-->
<robot name="rpr">
  <link name="base_link"/>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
    </visual>
  </link>

  <link name="boom">
    <inertial>
      <origin xyz="-0.5 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.125" iyz="0" izz="0.125"/>
    </inertial>
    <visual>
      <origin xyz="-0.5 0 0" rpy="0 0 0"/>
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

  <joint name="q1" type="continuous">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit velocity="3.0" effort="20.0"/>
  </joint>

  <joint name="q2" type="prismatic">
    <parent link="turret"/>
    <child link="boom"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.3" upper="2.0" velocity="2.0" effort="30.0"/>
  </joint>

  <joint name="theta" type="continuous">
    <parent link="boom"/>
    <child link="passive_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.0" velocity="1000.0"/>
  </joint>
</robot>
