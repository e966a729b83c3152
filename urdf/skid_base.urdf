<?xml version="1.0"?>
<!-- A four-wheel skid-steer base of Husky-like dimensions (robots/skid_ur5.toml mounts a UR5 on
     it; robots/omni_ur5.toml reads the same base as a mecanum one): wmm's own, written the way
     real ones are, the root base_link at axle height (the floor is 0.1651 m below it, found from
     the wheel contacts).
     Platform: 0.8 x 0.45 x 0.25 m box, 46 kg, from 0.065 m below to 0.185 m above the axle.
     Wheels: radius 0.1651 m, width 0.1143 m, 2.637 kg solid discs, wheelbase 0.512 m, track
     0.5708 m (Clearpath Husky's published figures); each on a continuous joint with an effort and
     velocity limit, the two of a side driven together (skid steer). -->
<robot name="skid_base">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.06"/>
      <mass value="46"/>
      <inertia ixx="1.0158333333333334" iyy="2.6929166666666666" izz="3.2295833333333333" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06"/>
      <geometry><box size="0.8 0.45 0.25"/></geometry>
      <material name="skid_yellow"><color rgba="0.95 0.75 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.06"/>
      <geometry><box size="0.8 0.45 0.25"/></geometry>
    </collision>
  </link>
  <link name="front_right_wheel_link">
    <inertial>
      <mass value="2.637"/>
      <inertia ixx="0.0208406" iyy="0.0208406" izz="0.0359393" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="skid_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1651" length="0.1143"/></geometry></collision>
  </link>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel_link"/>
    <origin xyz="0.256 -0.2854 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="6"/>
  </joint>
  <link name="front_left_wheel_link">
    <inertial>
      <mass value="2.637"/>
      <inertia ixx="0.0208406" iyy="0.0208406" izz="0.0359393" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="skid_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1651" length="0.1143"/></geometry></collision>
  </link>
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel_link"/>
    <origin xyz="0.256 0.2854 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="6"/>
  </joint>
  <link name="rear_right_wheel_link">
    <inertial>
      <mass value="2.637"/>
      <inertia ixx="0.0208406" iyy="0.0208406" izz="0.0359393" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="skid_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1651" length="0.1143"/></geometry></collision>
  </link>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel_link"/>
    <origin xyz="-0.256 -0.2854 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="6"/>
  </joint>
  <link name="rear_left_wheel_link">
    <inertial>
      <mass value="2.637"/>
      <inertia ixx="0.0208406" iyy="0.0208406" izz="0.0359393" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="skid_tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision><geometry><cylinder radius="0.1651" length="0.1143"/></geometry></collision>
  </link>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel_link"/>
    <origin xyz="-0.256 0.2854 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="6"/>
  </joint>
</robot>
