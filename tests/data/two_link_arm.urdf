<?xml version="1.0"?>
<!-- A physically realisable planar 2-link arm in the vertical x-z plane whose equations have the
     form of nlhinf.TwoLinkArm (formulation §1). Both joints turn about y; at q = 0 the arm hangs
     straight down (-z), gravity (0, 0, -9.81).
     Link 1: mass m1 = 8 kg, centre of mass lc1 = 0.25 m below joint 1, I1 = 0.2 kg m² about y
             through its centre of mass; joint 2 sits l1 = 0.5 m below joint 1.
     Link 2: mass m2 = 2.5 kg, centre of mass lc2 = 0.2 m below joint 2, I2 = 0.05 kg m².
     Hence (tests/test_urdf.py derives these by hand):
       m11 = I1 + m1 lc1² + I2 + m2 (l1² + lc2²) = 1.475,   m12 = m22 = I2 + m2 lc2² = 0.15,
       b = m2 l1 lc2 = 0.25,   g1 = (m1 lc1 + m2 l1) g = 3.25 g,   g2 = m2 lc2 g = 0.5 g.
     The constant part of M12 equals M22 for every rigid serial chain of this form; the paper's
     arm (m12 = 0.76 > m22 = 0.62) is therefore not one. -->
<robot name="two_link_arm">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="200" velocity="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
</robot>
