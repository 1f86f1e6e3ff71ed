<?xml version="1.0"?>
<robot name="planar_arm_6_muscles">
  <!-- written by configs/models/make_models.py: the rigid bodies of the .osim model of the same name -->
  <link name="ground"/>
  <link name="humerus">
    <inertial><origin xyz="0.15 0.0 0.0"/><mass value="2.0"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="ground"/><child link="humerus"/>
    <origin xyz="0.0 0.0 0.0"/><axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.5" upper="2.0" effort="1000" velocity="20"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.125 0.0 0.0"/><mass value="1.5"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.0078125" iyz="0" izz="0.0078125"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="humerus"/><child link="forearm"/>
    <origin xyz="0.3 0.0 0.0"/><axis xyz="0.0 0.0 1.0"/>
    <limit lower="0.0" upper="2.4" effort="1000" velocity="20"/>
  </joint>
  <link name="hand"/>
  <joint name="hand_fixed" type="fixed">
    <parent link="forearm"/><child link="hand"/><origin xyz="0.25 0.0 0.0"/>
  </joint>
</robot>
