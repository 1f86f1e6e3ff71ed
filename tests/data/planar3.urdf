<?xml version="1.0"?>
<robot name="planar_arm">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.4 0 0"/><mass value="1.2"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.06400000000000002" iyz="0" izz="0.06400000000000002"/></inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0.0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.3 0 0"/><mass value="0.7"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.021" iyz="0" izz="0.021"/></inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.8 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.2 0 0"/><mass value="0.3"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="0.004000000000000001" iyz="0" izz="0.004000000000000001"/></inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.6 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/><child link="tip"/><origin xyz="0.4 0 0"/>
  </joint>
</robot>
