<?xml version="1.0"?>
<robot name="servicer_gripper">
  <!-- Servicer spacecraft: 2 m cube bus (500 kg) with a 7-DOF arm and an end-effector tool.
       Dynamics from the shared reference robot; visual and collision geometry added. -->
  <material name="bus"><color rgba="0.75 0.72 0.55 1"/></material>
  <material name="arm"><color rgba="0.85 0.85 0.88 1"/></material>
  <material name="tool"><color rgba="0.2 0.25 0.3 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0.021 -0.014 0.035" rpy="0 0 0"/>
      <mass value="500"/>
      <inertia ixx="340.2" ixy="-4.3" ixz="6.2" iyy="318.6" iyz="-2.7" izz="352.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="2 2 2"/></geometry>
      <material name="bus"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="2 2 2"/></geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="1 0.25 -0.15" rpy="0.15 1.45 -0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.004 -0.011 0.216" rpy="0 0 0"/>
      <mass value="18"/>
      <inertia ixx="0.3258" ixy="0" ixz="0" iyy="0.3258" iyz="0" izz="0.0441"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.45"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.45"/></geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.45" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.012 0.003 0.21" rpy="0 0 0"/>
      <mass value="16"/>
      <inertia ixx="0.251836198456" ixy="-0.00165972328382" ixz="0.00740024353714" iyy="0.241657751112" iyz="0.0465590774074" izz="0.0445060504319"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.42"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.42"/></geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0.03 0.42" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="-0.006 0.009 0.2208" rpy="0 0 0"/>
      <mass value="14"/>
      <inertia ixx="0.2814" ixy="0" ixz="0" iyy="0.2814" iyz="0" izz="0.0252"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.48"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.24" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.48"/></geometry>
    </collision>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.48" rpy="0.05 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 -0.013 0.2" rpy="0.12 0 0.3"/>
      <mass value="12"/>
      <inertia ixx="0.169075" ixy="0" ixz="0" iyy="0.169075" iyz="0" izz="0.01815"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.4"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.4"/></geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.02 0 0.4" rpy="0.05 0 -0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.008 0 0.198" rpy="0 0 0"/>
      <mass value="9"/>
      <inertia ixx="0.150825" ixy="0" ixz="0" iyy="0.150825" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.22" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.44"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.22" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.44"/></geometry>
    </collision>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.44" rpy="0 0.1 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="-0.01 0.005 0.208" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.0948719243175" ixy="0" ixz="-0.0132673181114" iyy="0.0968770833333" iyz="0" izz="0.00909265901581"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.4"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.4"/></geometry>
    </collision>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.4" rpy="0 0 0.6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="200" velocity="2"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.003 0.004 0.168" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0755" ixy="0" ixz="0" iyy="0.0755" iyz="0" izz="0.004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.42"/></geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.42"/></geometry>
    </collision>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link7"/>
    <child link="ee_link"/>
    <origin xyz="0 0 0.42" rpy="0 0 0.785398163397"/>
  </joint>
  <link name="ee_link">
    <inertial>
      <origin xyz="0 0.01 0.06" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.018" ixy="0.001" ixz="0" iyy="0.016" iyz="-0.0005" izz="0.009"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.12"/></geometry>
      <material name="tool"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.16 0.16 0.12"/></geometry>
    </collision>
  </link>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="ee_link"/>
    <child link="finger_left"/>
    <origin xyz="0 0.03 0.14" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="100" velocity="0.1"/>
  </joint>
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.01 0.04" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00025" ixy="0" ixz="0" iyy="0.00022" iyz="0" izz="0.00006"/>
    </inertial>
    <visual>
      <origin xyz="0 0.01 0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.08"/></geometry>
      <material name="tool"/>
    </visual>
    <collision>
      <origin xyz="0 0.01 0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.08"/></geometry>
    </collision>
  </link>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="ee_link"/>
    <child link="finger_right"/>
    <origin xyz="0 -0.03 0.14" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="100" velocity="0.1"/>
  </joint>
  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.01 0.04" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00025" ixy="0" ixz="0" iyy="0.00022" iyz="0" izz="0.00006"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.01 0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.08"/></geometry>
      <material name="tool"/>
    </visual>
    <collision>
      <origin xyz="0 -0.01 0.04" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.08"/></geometry>
    </collision>
  </link>
</robot>
