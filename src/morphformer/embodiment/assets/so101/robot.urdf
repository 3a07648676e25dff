<?xml version="1.0"?>
<!-- SO-101 (SO-ARM100 family) 5-DoF arm + revolute jaw, primitive geometry; see SOURCES.md -->
<robot name="so101">
  <material name="grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.0312" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000189219" ixy="0" ixz="0" iyy="0.000189219" iyz="0" izz="0.00018375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <link name="shoulder">
    <inertial>
      <origin xyz="0.0152 0 0.0271" rpy="0 0.511162 0"/>
      <mass value="0.12"/>
      <inertia ixx="5.3138e-05" ixy="0" ixz="0" iyy="5.3138e-05" iyz="0" izz="2.904e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.015738 0 0.028059" rpy="0 0.511162 0"/>
      <geometry><cylinder radius="0.0198" length="0.010343"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.015738 0 0.028059" rpy="0 0.511162 0"/>
      <geometry><cylinder radius="0.0198" length="0.010343"/></geometry>
    </collision>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.014 0 0.0563" rpy="0 0.243724 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00011859" ixy="0" ixz="0" iyy="0.00011859" iyz="0" izz="1.28e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.014193 0 0.057076" rpy="0 0.243724 0"/>
      <geometry><cylinder radius="0.0144" length="0.075629"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.016"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.014193 0 0.057076" rpy="0 0.243724 0"/>
      <geometry><cylinder radius="0.0144" length="0.075629"/></geometry>
    </collision>
  </link>
  <link name="lower_arm">
    <inertial>
      <origin xyz="0.06745 0 0.0026" rpy="0 1.532268 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0001575" ixy="0" ixz="0" iyy="0.0001575" iyz="0" izz="1.125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.068199 0 0.002629" rpy="0 1.532268 0"/>
      <geometry><cylinder radius="0.0135" length="0.0965"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.068199 0 0.002629" rpy="0 1.532268 0"/>
      <geometry><cylinder radius="0.0135" length="0.0965"/></geometry>
    </collision>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.03055 0 0" rpy="0 1.570796 0"/>
      <mass value="0.06"/>
      <inertia ixx="2.16061e-05" ixy="0" ixz="0" iyy="2.16061e-05" iyz="0" izz="5.88e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.03125 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0126" length="0.0245"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.014"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.03125 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0126" length="0.0245"/></geometry>
    </collision>
  </link>
  <link name="gripper">
    <contact>
      <lateral_friction value="0.8"/>
      <spinning_friction value="0.02"/>
      <stiffness value="10000.0"/>
      <damping value="300.0"/>
    </contact>
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="1.66667e-05" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3.46667e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.05 -0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.012 0.024"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.04 0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.05 -0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.012 0.024"/></geometry>
    </collision>
  </link>
  <link name="jaw">
    <contact>
      <lateral_friction value="0.8"/>
      <spinning_friction value="0.02"/>
      <stiffness value="10000.0"/>
      <damping value="300.0"/>
    </contact>
    <inertial>
      <origin xyz="0.035 0.006 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1.8e-06" ixy="0" ixz="0" iyy="1.369e-05" iyz="0" izz="1.261e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.035 0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.012 0.024"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.035 0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.07 0.012 0.024"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base"/>
    <child link="shoulder"/>
    <origin xyz="0 0 0.0624" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.91986" upper="1.91986" effort="3" velocity="4.8"/>
  </joint>
  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <origin xyz="0.0304 0 0.0542" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.74533" upper="1.74533" effort="3" velocity="4.8"/>
  </joint>
  <joint name="elbow_flex" type="revolute">
    <parent link="upper_arm"/>
    <child link="lower_arm"/>
    <origin xyz="0.028 0 0.1126" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.69" upper="1.69" effort="3" velocity="4.8"/>
  </joint>
  <joint name="wrist_flex" type="revolute">
    <parent link="lower_arm"/>
    <child link="wrist"/>
    <origin xyz="0.1349 0 0.0052" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.65806" upper="1.65806" effort="3" velocity="4.8"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/>
    <child link="gripper"/>
    <origin xyz="0.0611 0 0" rpy="1.570796 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-2.74385" upper="2.84121" effort="3" velocity="4.8"/>
  </joint>
  <joint name="gripper" type="revolute">
    <parent link="gripper"/>
    <child link="jaw"/>
    <origin xyz="0.015 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.174533" upper="1.74533" effort="3" velocity="4.8"/>
  </joint>
</robot>
