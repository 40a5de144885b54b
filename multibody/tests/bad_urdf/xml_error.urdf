<?xml version="1.0"?>
<robot name="bad">
  <link name="base">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial>
  </link>
  <link name="a">
    <inertial>
  </link>
</robot>
