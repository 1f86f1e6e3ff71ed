<?xml version="1.0"?>
<robot name="arm7_muscles">
  <!-- written by configs/models/make_models.py: the rigid bodies of the .osim model of the same name -->
  <link name="ground"/>
  <link name="shoulder_link1">
    <inertial><origin xyz="0.0 0.0 0.0"/><mass value="0.05"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="shoulder_flexion" type="revolute">
    <parent link="ground"/><child link="shoulder_link1"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.3" upper="1.5" effort="1000" velocity="20"/>
  </joint>
  <link name="shoulder_link2">
    <inertial><origin xyz="0.0 0.0 0.0"/><mass value="0.05"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <parent link="shoulder_link1"/><child link="shoulder_link2"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="-1.0 0.0 0.0"/>
    <limit lower="0.0" upper="0.8" effort="1000" velocity="20"/>
  </joint>
  <link name="humerus">
    <inertial><origin xyz="0.0 -0.15 0.0"/><mass value="2.0"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="shoulder_rotation" type="revolute">
    <parent link="shoulder_link2"/><child link="humerus"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.8" upper="0.8" effort="1000" velocity="20"/>
  </joint>
  <link name="ulna">
    <inertial><origin xyz="0.0 -0.12 0.0"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.004"/></inertial>
  </link>
  <joint name="elbow_flexion" type="revolute">
    <parent link="humerus"/><child link="ulna"/>
    <origin xyz="0.0 -0.3 0.0"/><axis xyz="0.0 0.0 1.0"/>
    <limit lower="0.2" upper="2.2" effort="1000" velocity="20"/>
  </joint>
  <link name="radius">
    <inertial><origin xyz="0.0 -0.12 0.005"/><mass value="0.4"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="pronation" type="revolute">
    <parent link="ulna"/><child link="radius"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.0" upper="1.0" effort="1000" velocity="20"/>
  </joint>
  <link name="proximal_row">
    <inertial><origin xyz="0.0 0.0 0.0"/><mass value="0.05"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="wrist_flexion" type="revolute">
    <parent link="radius"/><child link="proximal_row"/>
    <origin xyz="0.0 -0.25 0.0"/><axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.8" upper="0.8" effort="1000" velocity="20"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.0 -0.06 0.0"/><mass value="0.4"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0005"/></inertial>
  </link>
  <joint name="wrist_deviation" type="revolute">
    <parent link="proximal_row"/><child link="hand"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.3" upper="0.3" effort="1000" velocity="20"/>
  </joint>
  <link name="hand_point"/>
  <joint name="hand_point_fixed" type="fixed">
    <parent link="hand"/><child link="hand_point"/><origin xyz="0.0 -0.08 0.0"/>
  </joint>
</robot>
