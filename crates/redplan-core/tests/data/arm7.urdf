<?xml version="1.0"?>
<!-- A made-up 7-axis arm for the tests: tilted joint origins, oblique axes, offset and rotated
     inertial frames, fixed joints on the chain, a continuous joint, a gripper with two prismatic
     fingers and a camera hanging off the chain. -->
<robot name="test_arm7">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0.1 -0.2 0.05" rpy="0 0 0.3"/></joint>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0.0011" ixz="-0.0007" iyy="0.02" iyz="0.0005" izz="0.03"/>
    </inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.010 -0.020 0.040" rpy="0.00 -0.00 0.20"/>
      <mass value="4.0"/>
      <inertia ixx="0.03" ixy="0.0011" ixz="-0.0007" iyy="0.035" iyz="0.0005" izz="0.02"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="90" velocity="2.0"/></joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.020 -0.015 0.030" rpy="0.10 -0.05 0.20"/>
      <mass value="3.5"/>
      <inertia ixx="0.034" ixy="0.0011" ixz="-0.0007" iyy="0.033" iyz="0.0005" izz="0.023"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0.05 0.02" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="90" velocity="2.0"/></joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.030 -0.010 0.020" rpy="0.20 -0.10 0.20"/>
      <mass value="2.7"/>
      <inertia ixx="0.038" ixy="0.0011" ixz="-0.0007" iyy="0.031000000000000003" iyz="0.0005" izz="0.026000000000000002"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 -0.3 0.01" rpy="1.2 0.1 -0.2"/><axis xyz="0.2 0.1 1"/><limit lower="-2.9" upper="2.9" effort="80" velocity="2.2"/></joint>
  <link name="link3_cover">    <inertial>
      <origin xyz="0.02 0 0" rpy="0.3 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/>
    </inertial></link>
  <joint name="cover_joint" type="fixed"><parent link="link3"/><child link="link3_cover"/><origin xyz="0 0 0.04" rpy="0.2 -0.1 0.5"/></joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.040 -0.005 0.010" rpy="0.30 -0.15 0.20"/>
      <mass value="2.2"/>
      <inertia ixx="0.041999999999999996" ixy="0.0011" ixz="-0.0007" iyy="0.029000000000000005" iyz="0.0005" izz="0.029"/>
    </inertial>
  </link>
  <joint name="j4" type="continuous"><parent link="link3_cover"/><child link="link4"/><origin xyz="0.08 0 0" rpy="1.5707963267948966 0 0.4"/><axis xyz="0 1 0"/><limit effort="80" velocity="2.2"/></joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.050 0.000 0.000" rpy="0.40 -0.20 0.20"/>
      <mass value="1.4"/>
      <inertia ixx="0.046" ixy="0.0011" ixz="-0.0007" iyy="0.027000000000000003" iyz="0.0005" izz="0.032"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="-0.08 0.35 0" rpy="-1.5707963267948966 0.3 0"/><axis xyz="1 0 0"/><limit lower="-2.9" upper="2.9" effort="15" velocity="2.6"/></joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.060 0.005 -0.010" rpy="0.50 -0.25 0.20"/>
      <mass value="1.1"/>
      <inertia ixx="0.05" ixy="0.0011" ixz="-0.0007" iyy="0.025" iyz="0.0005" izz="0.035"/>
    </inertial>
  </link>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0.02" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="12" velocity="2.6"/></joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.070 0.010 -0.020" rpy="0.60 -0.30 0.20"/>
      <mass value="0.6"/>
      <inertia ixx="0.054" ixy="0.0011" ixz="-0.0007" iyy="0.023000000000000003" iyz="0.0005" izz="0.038000000000000006"/>
    </inertial>
  </link>
  <joint name="j7" type="revolute"><parent link="link6"/><child link="link7"/><origin xyz="0.09 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0.6 0.8"/><limit lower="-2.9" upper="2.9" effort="12" velocity="3.0"/></joint>
  <link name="flange"/>
  <joint name="flange_joint" type="fixed"><parent link="link7"/><child link="flange"/><origin xyz="0 0 0.107" rpy="0 0 -0.7853981633974483"/></joint>
  <link name="hand">    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
    </inertial></link>
  <joint name="hand_joint" type="fixed"><parent link="flange"/><child link="hand"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="tcp"/>
  <joint name="tcp_joint" type="fixed"><parent link="hand"/><child link="tcp"/><origin xyz="0 0 0.1034" rpy="0 0 0"/></joint>
  <link name="left_finger">    <inertial>
      <origin xyz="0 0.01 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="5e-05"/>
    </inertial></link>
  <joint name="left_finger_joint" type="prismatic"><parent link="hand"/><child link="left_finger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="right_finger">    <inertial>
      <origin xyz="0 -0.01 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="5e-05"/>
    </inertial></link>
  <joint name="right_finger_joint" type="prismatic"><parent link="hand"/><child link="right_finger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="camera">    <inertial>
      <origin xyz="0.01 0.02 0" rpy="0 0.4 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0004"/>
    </inertial></link>
  <joint name="camera_joint" type="revolute"><parent link="link5"/><child link="camera"/><origin xyz="0.03 0 0.05" rpy="0 0 0.2"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
</robot>
