<?xml version="1.0"?>
<!-- iiwa14: a KUKA LBR iiwa 14 R820, written for autolfd by `cargo xtask robot iiwa14`.
     Joint offsets, limits, speeds and torques: KUKA's data sheet; masses and centres of
     mass: published identified values; inertia tensors: solid cylinders; geometry:
     generated frustums (meshes/), coloured link by link to tell them apart. No tool:
     scenarios attach one with [tool]. -->
<robot name="iiwa14">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_grey"><color rgba="0.85 0.86 0.88 1"/></material>
  <material name="link_orange"><color rgba="1 0.45 0.05 1"/></material>
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.025461" ixy="0" ixz="0" iyy="0.025461" iyz="0" izz="0.030250"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_0.stl"/></geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_0.stl"/></geometry>
    </collision>
  </link>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.014 0.097" rpy="0 0 0"/>
      <mass value="6.404"/>
      <inertia ixx="0.030889" ixy="0" ixz="0" iyy="0.030889" iyz="0" izz="0.018011"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_1.stl"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_1.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.003 0.064" rpy="0 0 0"/>
      <mass value="7.89"/>
      <inertia ixx="0.038592" ixy="0" ixz="0" iyy="0.038592" iyz="0" izz="0.022191"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_2.stl"/></geometry>
      <material name="link_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_2.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.019 0.126" rpy="0 0 0"/>
      <mass value="2.54"/>
      <inertia ixx="0.012941" ixy="0" ixz="0" iyy="0.012941" iyz="0" izz="0.006223"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_3.stl"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_3.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453292519943295" effort="176"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 -0.009 0.086" rpy="0 0 0"/>
      <mass value="4.82"/>
      <inertia ixx="0.019577" ixy="0" ixz="0" iyy="0.019577" iyz="0" izz="0.011809"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_4.stl"/></geometry>
      <material name="link_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_4.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.3089969389957472" effort="176"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 -0.013 0.094" rpy="0 0 0"/>
      <mass value="1.76"/>
      <inertia ixx="0.008670" ixy="0" ixz="0" iyy="0.008670" iyz="0" izz="0.003718"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_5.stl"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_5.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.2689280275926285" effort="110"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 -0.002 0.016" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.003617" ixy="0" ixz="0" iyy="0.003617" iyz="0" izz="0.004500"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_6.stl"/></geometry>
      <material name="link_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_6.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.0096" rpy="0 0 0"/>
      <mass value="0.42"/>
      <inertia ixx="0.000283" ixy="0" ixz="0" iyy="0.000283" iyz="0" izz="0.000425"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_7.stl"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://iiwa14/meshes/link_7.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
</robot>
