<?xml version='1.0' encoding='utf-8'?>
<robot name="paper_wmm">
  <link name="world"/>
  <link name="base_x"/>
  <link name="base_y"/>
  <link name="platform">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="50.0"/>
      <inertia ixx="0.3333333333333334" ixy="0.0" ixz="0.0" iyy="1.6666666666666667" iyz="0.0" izz="1.6666666666666667"/>
    </inertial>
    <visual name="platform_box">
      <geometry>
        <box size="0.6 0.2 0.2"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <material name="platform">
        <color rgba="0.2 0.35 0.65 1.0"/>
      </material>
    </visual>
    <collision name="platform_box">
      <geometry>
        <box size="0.6 0.2 0.2"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 0.0 0.0"/>
      <mass value="20.0"/>
      <inertia ixx="6.679166666666667" ixy="0.0" ixz="0.0" iyy="6.679166666666667" iyz="0.0" izz="0.025"/>
    </inertial>
    <visual name="link1_rod">
      <geometry>
        <cylinder radius="0.05" length="2.0"/>
      </geometry>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 0.0 0.0"/>
      <material name="link1">
        <color rgba="0.85 0.55 0.15 1.0"/>
      </material>
    </visual>
    <collision name="link1_rod">
      <geometry>
        <cylinder radius="0.05" length="2.0"/>
      </geometry>
      <origin xyz="0.0 0.0 1.0" rpy="0.0 0.0 0.0"/>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="3.3333333333333335" ixy="0.0" ixz="0.0" iyy="3.3333333333333335" iyz="0.0" izz="3.3333333333333335"/>
    </inertial>
    <visual name="link2_rod">
      <geometry>
        <cylinder radius="0.04" length="2.0"/>
      </geometry>
      <origin xyz="1.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="link2">
        <color rgba="0.9 0.75 0.2 1.0"/>
      </material>
    </visual>
    <collision name="link2_rod">
      <geometry>
        <cylinder radius="0.04" length="2.0"/>
      </geometry>
      <origin xyz="1.0 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
  </link>
  <link name="ee">
    <visual name="ee_ball">
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="ee">
        <color rgba="0.8 0.1 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="right_wheel">
    <visual name="right_wheel_disc">
      <geometry>
        <cylinder radius="0.15" length="0.05"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <material name="wheel">
        <color rgba="0.1 0.1 0.1 1.0"/>
      </material>
    </visual>
    <collision name="right_wheel_disc">
      <geometry>
        <cylinder radius="0.15" length="0.05"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    </collision>
  </link>
  <link name="left_wheel">
    <visual name="left_wheel_disc">
      <geometry>
        <cylinder radius="0.15" length="0.05"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <material name="wheel">
        <color rgba="0.1 0.1 0.1 1.0"/>
      </material>
    </visual>
    <collision name="left_wheel_disc">
      <geometry>
        <cylinder radius="0.15" length="0.05"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    </collision>
  </link>
  <link name="caster">
    <visual name="caster_ball">
      <geometry>
        <sphere radius="0.075"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="wheel">
        <color rgba="0.1 0.1 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="base_x"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit effort="10000.0" velocity="100.0" lower="-10.0" upper="10.0"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="base_x"/>
    <child link="base_y"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="10000.0" velocity="100.0" lower="-10.0" upper="10.0"/>
  </joint>
  <joint name="phi" type="revolute">
    <parent link="base_y"/>
    <child link="platform"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="10000.0" velocity="100.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="theta1" type="revolute">
    <parent link="platform"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="10000.0" velocity="100.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="theta2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 2.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="10000.0" velocity="100.0" lower="-1.5707963267948966" upper="1.5707963267948966"/>
  </joint>
  <joint name="ee_fixed" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="2.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="right_wheel_fixed" type="fixed">
    <parent link="platform"/>
    <child link="right_wheel"/>
    <origin xyz="-0.2 -0.15 -0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="left_wheel_fixed" type="fixed">
    <parent link="platform"/>
    <child link="left_wheel"/>
    <origin xyz="-0.2 0.15 -0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <joint name="caster_fixed" type="fixed">
    <parent link="platform"/>
    <child link="caster"/>
    <origin xyz="0.22499999999999998 0.0 -0.175" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
