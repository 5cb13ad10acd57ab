<?xml version="1.0"?>
<!-- optikin's default rover (calib/rover.yaml) as a URDF: the same links, joints and boxes.
     The Ackermann knuckles are <mimic>s here (a URDF cannot say Ackermann); the markers file
     default_rover_markers.yaml replaces them with the geometry and adds the markers. -->
<robot name="poster_rover">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <geometry><box size="0.24 0.26 0.08"/></geometry>
      <material name="body"><color rgba="0.55 0.55 0.52 1"/></material>
    </visual>
  </link>
  <link name="fisheye_optical">
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="base_link"/>
    <child link="fisheye_optical"/>
    <origin xyz="0 0 0" rpy="3.1415926535897931 0 0"/>
  </joint>
  <link name="front_axle_slide">
  </link>
  <link name="front_axle">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.56 0.04 0.03"/></geometry>
      <material name="beam"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.14 0 0.018" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="plate"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.14 0 0.018" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="plate"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="front_steer_link">
    <visual>
      <origin xyz="0 0.07 0.005" rpy="0 0 0"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="linkage"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <joint name="front_axle_height" type="prismatic">
    <parent link="base_link"/>
    <child link="front_axle_slide"/>
    <origin xyz="0 0.3 -0.25" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.06" upper="0.06" effort="10" velocity="5"/>
  </joint>
  <joint name="front_axle_roll" type="revolute">
    <parent link="front_axle_slide"/>
    <child link="front_axle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="5"/>
  </joint>
  <joint name="front_steer" type="revolute">
    <parent link="front_axle"/>
    <child link="front_steer_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="5"/>
  </joint>
  <link name="wheel_fl_knuckle">
  </link>
  <link name="wheel_fl">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.08"/></geometry>
    </visual>
  </link>
  <joint name="wheel_fl_steer" type="revolute">
    <parent link="front_axle"/>
    <child link="wheel_fl_knuckle"/>
    <origin xyz="-0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="10" velocity="5"/>
    <mimic joint="front_steer" multiplier="1" offset="0"/>
  </joint>
  <joint name="wheel_fl" type="continuous">
    <parent link="wheel_fl_knuckle"/>
    <child link="wheel_fl"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <link name="wheel_fr_knuckle">
  </link>
  <link name="wheel_fr">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.08"/></geometry>
    </visual>
  </link>
  <joint name="wheel_fr_steer" type="revolute">
    <parent link="front_axle"/>
    <child link="wheel_fr_knuckle"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="10" velocity="5"/>
    <mimic joint="front_steer" multiplier="1" offset="0"/>
  </joint>
  <joint name="wheel_fr" type="continuous">
    <parent link="wheel_fr_knuckle"/>
    <child link="wheel_fr"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <link name="rear_axle_slide">
  </link>
  <link name="rear_axle">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.56 0.04 0.03"/></geometry>
      <material name="beam"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.14 0 0.018" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="plate"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.14 0 0.018" rpy="0 0 0"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="plate"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="rear_steer_link">
    <visual>
      <origin xyz="0 -0.07 0.005" rpy="0 0 0"/>
      <geometry><box size="0.3 0.02 0.015"/></geometry>
      <material name="linkage"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <joint name="rear_axle_height" type="prismatic">
    <parent link="base_link"/>
    <child link="rear_axle_slide"/>
    <origin xyz="0 -0.3 -0.25" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.06" upper="0.06" effort="10" velocity="5"/>
  </joint>
  <joint name="rear_axle_roll" type="revolute">
    <parent link="rear_axle_slide"/>
    <child link="rear_axle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="5"/>
  </joint>
  <joint name="rear_steer" type="revolute">
    <parent link="rear_axle"/>
    <child link="rear_steer_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="5"/>
  </joint>
  <link name="wheel_rl_knuckle">
  </link>
  <link name="wheel_rl">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.08"/></geometry>
    </visual>
  </link>
  <joint name="wheel_rl_steer" type="revolute">
    <parent link="rear_axle"/>
    <child link="wheel_rl_knuckle"/>
    <origin xyz="-0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="10" velocity="5"/>
    <mimic joint="rear_steer" multiplier="1" offset="0"/>
  </joint>
  <joint name="wheel_rl" type="continuous">
    <parent link="wheel_rl_knuckle"/>
    <child link="wheel_rl"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <link name="wheel_rr_knuckle">
  </link>
  <link name="wheel_rr">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.11" length="0.08"/></geometry>
    </visual>
  </link>
  <joint name="wheel_rr_steer" type="revolute">
    <parent link="rear_axle"/>
    <child link="wheel_rr_knuckle"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="10" velocity="5"/>
    <mimic joint="rear_steer" multiplier="1" offset="0"/>
  </joint>
  <joint name="wheel_rr" type="continuous">
    <parent link="wheel_rr_knuckle"/>
    <child link="wheel_rr"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
</robot>
