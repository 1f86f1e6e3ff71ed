<?xml version="1.0"?>
<!-- The 3-DoF arm of configs/urdf/arm3.urdf with a tool-roll joint whose axis runs through the tool point (as a
     Panda's last joint does through its TCP): for the position task its Jacobian column is zero, so the force set's
     candidate facets include rows with a vanishing task normal. The roll body is off-axis, so gravity loads it. -->
<robot name="arm4_roll">
  <link name="base"/>
  <link name="turret">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.003"/></inertial>
  </link>
  <joint name="base_yaw" type="revolute">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" effort="40" velocity="3"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.2"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 -1 0"/>
    <limit lower="-1.5708" upper="1.9199" effort="40" velocity="3"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.175 0 0"/><mass value="0.8"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0082" iyz="0" izz="0.0082"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.6180" effort="30" velocity="3"/>
  </joint>
  <link name="roll_body">
    <inertial><origin xyz="0.02 0.03 0"/><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="tool_roll" type="revolute">
    <parent link="forearm"/><child link="roll_body"/><origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" effort="5" velocity="3"/>
  </joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed">
    <parent link="roll_body"/><child link="tool"/><origin xyz="0.05 0 0"/>
  </joint>
</robot>
