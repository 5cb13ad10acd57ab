<?xml version="1.0"?>
<!-- The rocker-bogie rover of calib/rocker_bogie.yaml as a URDF: the same links, joints and
     boxes, the differential as a <mimic>. rocker_bogie_markers.yaml adds what a URDF cannot say
     (the camera file, the state, the tags and the wheels); imported with it as the markers file
     of `optikin rover import`, it gives calib/rocker_bogie.yaml's forward kinematics to 1e-12
     (tests/io/urdf_import_test.cc). -->
<robot name="rocker_bogie">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <geometry><box size="0.22 0.3 0.08"/></geometry>
      <material name="base_link_0"><color rgba="0.62 0.6 0.55 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.06 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.36 0.03 0.03"/></geometry>
      <material name="base_link_1"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <link name="rocker_left">
    <visual>
      <origin xyz="0 0.12 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.035 0.3 0.025"/></geometry>
      <material name="rocker_left_0"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.04 0.26 0.02" rpy="0 0 0"/>
      <geometry><box size="0.1 0.03 0.02"/></geometry>
      <material name="rocker_left_1"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.1 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.035 0.22 0.025"/></geometry>
      <material name="rocker_left_2"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.12 0.0055" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.006"/></geometry>
      <material name="rocker_left_3"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="rocker_right">
    <visual>
      <origin xyz="0 0.12 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.035 0.3 0.025"/></geometry>
      <material name="rocker_right_0"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.04 0.26 0.02" rpy="0 0 0"/>
      <geometry><box size="0.1 0.03 0.02"/></geometry>
      <material name="rocker_right_1"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.1 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.035 0.22 0.025"/></geometry>
      <material name="rocker_right_2"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.12 0.0055" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.006"/></geometry>
      <material name="rocker_right_3"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="bogie_left">
    <visual>
      <origin xyz="0 -0.02 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.035 0.34 0.025"/></geometry>
      <material name="bogie_left_0"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.14 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.04"/></geometry>
      <material name="bogie_left_1"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.07 0.14 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.1 0.02 0.02"/></geometry>
      <material name="bogie_left_2"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.18 0.03" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.08"/></geometry>
      <material name="bogie_left_3"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.04 -0.18 0.07" rpy="0 0 0"/>
      <geometry><box size="0.1 0.03 0.02"/></geometry>
      <material name="bogie_left_4"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.08 0.0055" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.006"/></geometry>
      <material name="bogie_left_5"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="bogie_right">
    <visual>
      <origin xyz="0 -0.02 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.035 0.34 0.025"/></geometry>
      <material name="bogie_right_0"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.14 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.04"/></geometry>
      <material name="bogie_right_1"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.07 0.14 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.1 0.02 0.02"/></geometry>
      <material name="bogie_right_2"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.18 0.03" rpy="0 0 0"/>
      <geometry><box size="0.025 0.025 0.08"/></geometry>
      <material name="bogie_right_3"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.04 -0.18 0.07" rpy="0 0 0"/>
      <geometry><box size="0.1 0.03 0.02"/></geometry>
      <material name="bogie_right_4"><color rgba="0.35 0.35 0.38 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.08 0.0055" rpy="0 0 0"/>
      <geometry><box size="0.07 0.07 0.006"/></geometry>
      <material name="bogie_right_5"><color rgba="1 1 1 1"/></material>
    </visual>
  </link>
  <link name="knuckle_fl">
    <visual>
      <origin xyz="0 0.07 0.05" rpy="0.6530185099053825 0.4728960907565034 0.16282828962076715"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="knuckle_fl_0"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.02 0.03 0.15"/></geometry>
      <material name="knuckle_fl_1"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.02 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.02"/></geometry>
      <material name="knuckle_fl_2"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.04 0.015" rpy="0 0 0"/>
      <geometry><box size="0.015 0.06 0.01"/></geometry>
      <material name="knuckle_fl_3"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <link name="knuckle_fr">
    <visual>
      <origin xyz="0 0.07 0.05" rpy="0.6530185099053825 -0.4728960907565034 -0.16282828962076715"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="knuckle_fr_0"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.02 0.03 0.15"/></geometry>
      <material name="knuckle_fr_1"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.02 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.02"/></geometry>
      <material name="knuckle_fr_2"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0.04 0.015" rpy="0 0 0"/>
      <geometry><box size="0.015 0.06 0.01"/></geometry>
      <material name="knuckle_fr_3"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <link name="knuckle_rl">
    <visual>
      <origin xyz="0 -0.07 0.05" rpy="-0.6530185099053825 0.4728960907565034 -0.16282828962076715"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="knuckle_rl_0"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.02 0.03 0.15"/></geometry>
      <material name="knuckle_rl_1"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.02 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.02"/></geometry>
      <material name="knuckle_rl_2"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.04 0.015" rpy="0 0 0"/>
      <geometry><box size="0.015 0.06 0.01"/></geometry>
      <material name="knuckle_rl_3"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <link name="knuckle_rr">
    <visual>
      <origin xyz="0 -0.07 0.05" rpy="-0.6530185099053825 -0.4728960907565034 0.16282828962076715"/>
      <geometry><box size="0.09 0.09 0.006"/></geometry>
      <material name="knuckle_rr_0"><color rgba="1 1 1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.02 0.03 0.15"/></geometry>
      <material name="knuckle_rr_1"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.02 0 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.02"/></geometry>
      <material name="knuckle_rr_2"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 -0.04 0.015" rpy="0 0 0"/>
      <geometry><box size="0.015 0.06 0.01"/></geometry>
      <material name="knuckle_rr_3"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
  </link>
  <link name="wheel_fl">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="wheel_fr">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="wheel_ml">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="wheel_mr">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="wheel_rl">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="wheel_rr">
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.09" length="0.07"/></geometry>
    </visual>
  </link>
  <link name="mast_camera_optical"/>
  <joint name="mast_camera" type="fixed">
    <parent link="base_link"/>
    <child link="mast_camera_optical"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 0 0"/>
  </joint>
  <joint name="rocker_left" type="revolute">
    <parent link="base_link"/>
    <child link="rocker_left"/>
    <origin xyz="-0.18 0.06 -0.18" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.35" upper="0.35" effort="20" velocity="2"/>
  </joint>
  <joint name="rocker_right" type="revolute">
    <parent link="base_link"/>
    <child link="rocker_right"/>
    <origin xyz="0.18 0.06 -0.18" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.35" upper="0.35" effort="20" velocity="2"/>
    <mimic joint="rocker_left" multiplier="-1"/>
  </joint>
  <joint name="bogie_left" type="revolute">
    <parent link="rocker_left"/>
    <child link="bogie_left"/>
    <origin xyz="0 -0.2 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="20" velocity="2"/>
  </joint>
  <joint name="bogie_right" type="revolute">
    <parent link="rocker_right"/>
    <child link="bogie_right"/>
    <origin xyz="0 -0.2 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="20" velocity="2"/>
  </joint>
  <joint name="steer_fl" type="revolute">
    <parent link="rocker_left"/>
    <child link="knuckle_fl"/>
    <origin xyz="-0.08 0.26 0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="20" velocity="2"/>
  </joint>
  <joint name="steer_fr" type="revolute">
    <parent link="rocker_right"/>
    <child link="knuckle_fr"/>
    <origin xyz="0.08 0.26 0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="20" velocity="2"/>
  </joint>
  <joint name="steer_rl" type="revolute">
    <parent link="bogie_left"/>
    <child link="knuckle_rl"/>
    <origin xyz="-0.08 -0.18 0.07" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="20" velocity="2"/>
  </joint>
  <joint name="steer_rr" type="revolute">
    <parent link="bogie_right"/>
    <child link="knuckle_rr"/>
    <origin xyz="0.08 -0.18 0.07" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="0.9" effort="20" velocity="2"/>
  </joint>
  <joint name="wheel_fl" type="continuous">
    <parent link="knuckle_fl"/>
    <child link="wheel_fl"/>
    <origin xyz="-0.06 0 -0.11" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="wheel_fr" type="continuous">
    <parent link="knuckle_fr"/>
    <child link="wheel_fr"/>
    <origin xyz="0.06 0 -0.11" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="wheel_ml" type="continuous">
    <parent link="bogie_left"/>
    <child link="wheel_ml"/>
    <origin xyz="-0.14 0.14 -0.04" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="wheel_mr" type="continuous">
    <parent link="bogie_right"/>
    <child link="wheel_mr"/>
    <origin xyz="0.14 0.14 -0.04" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="wheel_rl" type="continuous">
    <parent link="knuckle_rl"/>
    <child link="wheel_rl"/>
    <origin xyz="-0.06 0 -0.11" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <joint name="wheel_rr" type="continuous">
    <parent link="knuckle_rr"/>
    <child link="wheel_rr"/>
    <origin xyz="0.06 0 -0.11" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
  </joint>
</robot>
