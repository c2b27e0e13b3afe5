<?xml version="1.0"?>
<!--
  PRR robot: a cart on a rail along x (active prismatic q1), an arm on the
  cart (active revolute q2, its angle from x) and a passive link at the
  arm's tip, in the horizontal plane. Uniform bars: centre of mass at
  mid-length, izz = m a^2 / 12 about it.
    cart: 2.0 kg, q1 in [-1, 3] m, |q1'| <= 4 m/s, |f1| <= 60 N;
    arm: 1.0 m, 1.5 kg, q2 in [-1.4, 1.4] rad (pointing forward, away from
         the singular upright poses q2 = +-pi/2), |q2'| <= 3 rad/s,
         |tau2| <= 10 N m;
    passive link: the PPR's (1.0 m, 1.0 kg, d = 0.5 m, I3 = 1/12 kg m^2).
  Units: m, kg, rad, N, N m.
-->
<robot name="prr">
  <link name="world"/>
  <link name="rail"/>
  <joint name="rail_mount" type="fixed">
    <parent link="world"/>
    <child link="rail"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>

  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <geometry><box size="0.2 0.1 0.05"/></geometry>
    </visual>
  </link>

  <link name="arm">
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

  <joint name="q1" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="3.0" velocity="4.0" effort="60.0"/>
  </joint>

  <joint name="q2" type="revolute">
    <parent link="cart"/>
    <child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.4" upper="1.4" velocity="3.0" effort="10.0"/>
  </joint>

  <joint name="theta" type="continuous">
    <parent link="arm"/>
    <child link="passive_link"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.0" velocity="1000.0"/>
  </joint>
</robot>
