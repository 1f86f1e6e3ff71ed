<?xml version="1.0"?>
<!-- A 7-joint human-like right arm for actdesign's muscle studies: a spherical shoulder as three revolute joints
     (yaw about z, pitch about -y, roll about the humerus), an elbow (about -y), and a three-joint wrist (forearm roll,
     wrist pitch, wrist yaw) at the distal end of the forearm. At q = 0 the arm points forward along the world x axis,
     horizontally, from a shoulder at the world origin; z is up, +y is medial (towards the body). Flexion (pitch,
     elbow, wrist pitch) turns towards +z: the anterior side of every segment is +z.
     Lengths and masses of an adult arm (upper arm 0.30 m, 2.0 kg; forearm 0.27 m, 1.2 kg; hand 0.08 m to the palm,
     0.45 kg); links are uniform rods (inertia m l^2 / 12 across, m r^2 / 2 along with r = 0.04 m). The three small
     links between the shoulder joints and between the wrist joints carry 0.01 kg each. No meshes. -->
<robot name="arm7">
  <link name="torso"/>
  <link name="shoulder_link1">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="torso"/><child link="shoulder_link1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="80" velocity="4"/>
  </joint>
  <link name="shoulder_link2">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_link1"/><child link="shoulder_link2"/>
    <origin xyz="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.0472" upper="2.618" effort="80" velocity="4"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.15 0 0"/><mass value="2.0"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="shoulder_roll" type="revolute">
    <parent link="shoulder_link2"/><child link="upper_arm"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="60" velocity="4"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.135 0 0"/><mass value="1.2"/>
      <inertia ixx="0.00096" ixy="0" ixz="0" iyy="0.00729" iyz="0" izz="0.00729"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.30 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.618" effort="60" velocity="4"/>
  </joint>
  <link name="wrist_link1">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist_link1"/>
    <origin xyz="0.27 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="20" velocity="6"/>
  </joint>
  <link name="wrist_link2">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_link1"/><child link="wrist_link2"/>
    <origin xyz="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.2217" upper="1.2217" effort="20" velocity="6"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.04 0 0"/><mass value="0.45"/>
      <inertia ixx="0.00036" ixy="0" ixz="0" iyy="0.00042" iyz="0" izz="0.00042"/></inertial>
  </link>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_link2"/><child link="hand"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5236" upper="0.5236" effort="20" velocity="6"/>
  </joint>
  <link name="palm"/>
  <joint name="palm_joint" type="fixed">
    <parent link="hand"/><child link="palm"/><origin xyz="0.08 0 0"/>
  </joint>
</robot>
