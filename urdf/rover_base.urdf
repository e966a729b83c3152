<?xml version="1.0"?>
<!-- A differential-drive base written the way real ones are (robots/rover_panda.toml mounts a
     Panda on it): the root base_link at axle height (the floor is 0.1 m below it, found from the
     wheel contacts), wheel joints turned with a rounded rpy="-1.57 0 0" about their z axis, a
     passive caster (swivel and wheel, locked by wmm with a note).
     Platform: 0.6 x 0.45 x 0.2 m box, 30 kg, from 0.05 m below to 0.15 m above the axle.
     Wheels: radius 0.1 m, width 0.05 m, 1.5 kg solid discs, track 0.5 m. -->
<robot name="rover_base">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="30"/>
      <inertia ixx="0.60625" iyy="1.0" izz="1.40625" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.6 0.45 0.2"/></geometry>
      <material name="rover_blue"><color rgba="0.2 0.35 0.65 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.6 0.45 0.2"/></geometry>
    </collision>
  </link>
  <link name="right_wheel_link">
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0040625" iyy="0.0040625" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="rover_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel_link"/>
    <origin xyz="0 -0.25 0" rpy="-1.57 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="20"/>
  </joint>
  <link name="left_wheel_link">
    <inertial>
      <mass value="1.5"/>
      <inertia ixx="0.0040625" iyy="0.0040625" izz="0.0075" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="rover_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel_link"/>
    <origin xyz="0 0.25 0" rpy="-1.57 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="20"/>
  </joint>
  <link name="caster_swivel_link">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.0002" iyy="0.0002" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="caster_swivel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_swivel_link"/>
    <origin xyz="-0.25 0 -0.03"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="caster_wheel_link">
    <inertial>
      <mass value="0.3"/>
      <inertia ixx="0.0000775" iyy="0.000135" izz="0.0000775" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="rover_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="caster_wheel_joint" type="continuous">
    <parent link="caster_swivel_link"/>
    <child link="caster_wheel_link"/>
    <origin xyz="-0.03 0 -0.04"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
