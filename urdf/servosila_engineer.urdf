<?xml version="1.0"?>
<!-- The Servosila Engineer, approximately. Joint names, axes and limits are the
     bridge's (joint_states: waist, shoulder, elbow, neck, flippers, left_track_wheel,
     right_track_wheel; the limits are the lab's encoder ranges in radians, see
     config/teleop.yaml). The dimensions are guesses from photographs and one figure of
     the paper (a track belt of 1.15 m): chassis 0.46 x 0.30 x 0.15 m, sprockets of
     0.1 m radius 0.26 m apart (2 x 0.26 + 2 pi 0.1 = 1.15 m), flippers 0.30 m, arm
     segments 0.40 m and 0.35 m. Where the real robot's zero pose lies for each joint
     is not published either: here every joint at 0 is a straight, level arm pointing
     forward, with the head (neck 0) pointing down. Frames are REP 103 (x forward, y
     left, z up); the cameras' optical frames (z forward, x right, y down) carry the
     frame_ids of config/cameras.yaml. Debian 12 has no xacro, so this is plain URDF. check_urdf (liburdfdom-tools) runs on it in
     scripts/test. -->
<robot name="servosila_engineer">
  <material name="body"><color rgba="0.85 0.55 0.10 1"/></material>
  <material name="track"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="arm"><color rgba="0.75 0.75 0.75 1"/></material>
  <material name="lens"><color rgba="0.05 0.05 0.30 1"/></material>

  <!-- REP 120: base_footprint is the root, on the ground under the chassis' centre
       (odometry's child frame: the bridge publishes odom -> base_footprint); base_link
       is the chassis' centre at sprocket height, 0.1 m above it (the sprockets' radius:
       the tracks' and the sprockets' bottom is z = 0 of base_footprint). The arm, the
       cameras and every grasp pose hang off base_link. -->
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.1"/>
  </joint>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.02"/>
      <geometry><box size="0.46 0.30 0.15"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02"/>
      <geometry><box size="0.46 0.30 0.15"/></geometry>
    </collision>
  </link>

  <!-- The tracks: a belt around two sprockets; the front sprocket turns with the belt
       (its angle is joint_states' <side>_track_wheel: travel / 0.1 m). -->
  <link name="left_track">
    <visual>
      <geometry><box size="0.46 0.08 0.2"/></geometry>
      <material name="track"/>
    </visual>
      <collision>
      <geometry><box size="0.46 0.08 0.2"/></geometry>
    </collision>
</link>
  <joint name="left_track_joint" type="fixed">
    <parent link="base_link"/>
    <child link="left_track"/>
    <origin xyz="0 0.19 0"/>
  </joint>
  <link name="right_track">
    <visual>
      <geometry><box size="0.46 0.08 0.2"/></geometry>
      <material name="track"/>
    </visual>
      <collision>
      <geometry><box size="0.46 0.08 0.2"/></geometry>
    </collision>
</link>
  <joint name="right_track_joint" type="fixed">
    <parent link="base_link"/>
    <child link="right_track"/>
    <origin xyz="0 -0.19 0"/>
  </joint>
  <link name="left_track_wheel_link">
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.1" length="0.085"/></geometry>
      <material name="arm"/>
    </visual>
  </link>
  <joint name="left_track_wheel" type="continuous">
    <parent link="left_track"/>
    <child link="left_track_wheel_link"/>
    <origin xyz="0.13 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="right_track_wheel_link">
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.1" length="0.085"/></geometry>
      <material name="arm"/>
    </visual>
  </link>
  <joint name="right_track_wheel" type="continuous">
    <parent link="right_track"/>
    <child link="right_track_wheel_link"/>
    <origin xyz="0.13 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <!-- The flippers: one joint for the pair, at the front sprockets' axle. At 0 they
       point forward, level; positive raises their tips (about -y). -->
  <link name="flippers_link">
    <visual>
      <origin xyz="0.15 0.24 0"/>
      <geometry><box size="0.30 0.05 0.08"/></geometry>
      <material name="track"/>
    </visual>
    <visual>
      <origin xyz="0.15 -0.24 0"/>
      <geometry><box size="0.30 0.05 0.08"/></geometry>
      <material name="track"/>
    </visual>
      <collision>
      <origin xyz="0.15 0.24 0"/>
      <geometry><box size="0.30 0.05 0.08"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.15 -0.24 0"/>
      <geometry><box size="0.30 0.05 0.08"/></geometry>
    </collision>
</link>
  <joint name="flippers" type="revolute">
    <parent link="base_link"/>
    <child link="flippers_link"/>
    <origin xyz="0.13 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6232" upper="4.0143" effort="200" velocity="1.0"/>
  </joint>

  <!-- The arm: waist (about z) on the chassis' top, shoulder and elbow (about -y:
       positive lifts), the neck (about -y) carrying the head with the four cameras
       and the gripper. -->
  <link name="waist_link">
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.08" length="0.06"/></geometry>
      <material name="arm"/>
    </visual>
      <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.08" length="0.06"/></geometry>
    </collision>
</link>
  <joint name="waist" type="revolute">
    <parent link="base_link"/>
    <child link="waist_link"/>
    <origin xyz="-0.10 0 0.095"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.7385" upper="2.3963" effort="100" velocity="1.0"/>
  </joint>
  <link name="upper_arm_link">
    <visual>
      <origin xyz="0.20 0 0"/>
      <geometry><box size="0.40 0.06 0.06"/></geometry>
      <material name="arm"/>
    </visual>
      <collision>
      <origin xyz="0.20 0 0"/>
      <geometry><box size="0.40 0.06 0.06"/></geometry>
    </collision>
</link>
  <joint name="shoulder" type="revolute">
    <parent link="waist_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.08"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2862" upper="1.9931" effort="100" velocity="1.0"/>
  </joint>
  <link name="forearm_link">
    <visual>
      <origin xyz="0.175 0 0"/>
      <geometry><box size="0.35 0.05 0.05"/></geometry>
      <material name="arm"/>
    </visual>
      <collision>
      <origin xyz="0.175 0 0"/>
      <geometry><box size="0.35 0.05 0.05"/></geometry>
    </collision>
</link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0.40 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.7856" upper="0.0" effort="100" velocity="1.0"/>
  </joint>
  <link name="head_link">
    <visual>
      <origin xyz="0.06 0 0"/>
      <geometry><box size="0.12 0.14 0.08"/></geometry>
      <material name="body"/>
    </visual>
      <collision>
      <origin xyz="0.06 0 0"/>
      <geometry><box size="0.12 0.14 0.08"/></geometry>
    </collision>
</link>
  <!-- The neck's range (0 .. 188.8 degrees) lies on one side of its zero: at 0 the
       head points straight down from the forearm (the grasping pose), at 90 degrees
       it continues the forearm, at 188.8 it is folded up and back. -->
  <joint name="neck" type="revolute">
    <parent link="forearm_link"/>
    <child link="head_link"/>
    <origin xyz="0.35 0 0" rpy="0 1.5708 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="3.2952" effort="50" velocity="1.0"/>
  </joint>
  <!-- The gripper: its fingers (device 2) and rotation (device 3) report counts
       whose range nobody published, so the model keeps it closed and fixed. -->
  <link name="gripper_link">
    <visual>
      <origin xyz="0.05 0 0"/>
      <geometry><box size="0.10 0.10 0.03"/></geometry>
      <material name="arm"/>
    </visual>
      <!-- The palm and the closed fingers, up to the fingertips (the tool frame, 0.09 m
         out): the visual's last centimetre is the drawing's, not the fingers'. -->
    <collision>
      <origin xyz="0.045 0 0"/>
      <geometry><box size="0.09 0.10 0.03"/></geometry>
    </collision>
</link>
  <joint name="gripper_joint" type="fixed">
    <parent link="head_link"/>
    <child link="gripper_link"/>
    <origin xyz="0.12 0 -0.05"/>
  </joint>
  <!-- The point between the fingertips that a grasp pose names: x is the approach
       direction, z the head's up (REP 103 as the head). -->
  <link name="gripper_tool_frame"/>
  <joint name="gripper_tool_joint" type="fixed">
    <parent link="gripper_link"/>
    <child link="gripper_tool_frame"/>
    <origin xyz="0.09 0 0"/>
  </joint>

  <!-- The cameras: front zoom and the stereo pair look forward from the head, the
       rear camera backward. Each has a body link and an optical frame. -->
  <link name="front_zoom_link">
    <visual><geometry><cylinder radius="0.015" length="0.02"/></geometry><material name="lens"/></visual>
    <collision><geometry><cylinder radius="0.015" length="0.02"/></geometry></collision>
  </link>
  <joint name="front_zoom_joint" type="fixed">
    <parent link="head_link"/>
    <child link="front_zoom_link"/>
    <origin xyz="0.12 0 0.02"/>
  </joint>
  <link name="front_zoom_optical_frame"/>
  <joint name="front_zoom_optical_joint" type="fixed">
    <parent link="front_zoom_link"/>
    <child link="front_zoom_optical_frame"/>
    <origin rpy="-1.5708 0 -1.5708"/>
  </joint>
  <link name="stereo_left_link">
    <visual><geometry><cylinder radius="0.01" length="0.02"/></geometry><material name="lens"/></visual>
    <collision><geometry><cylinder radius="0.01" length="0.02"/></geometry></collision>
  </link>
  <joint name="stereo_left_joint" type="fixed">
    <parent link="head_link"/>
    <child link="stereo_left_link"/>
    <origin xyz="0.12 0.05 0.02"/>
  </joint>
  <link name="stereo_left_optical_frame"/>
  <joint name="stereo_left_optical_joint" type="fixed">
    <parent link="stereo_left_link"/>
    <child link="stereo_left_optical_frame"/>
    <origin rpy="-1.5708 0 -1.5708"/>
  </joint>
  <link name="stereo_right_link">
    <visual><geometry><cylinder radius="0.01" length="0.02"/></geometry><material name="lens"/></visual>
    <collision><geometry><cylinder radius="0.01" length="0.02"/></geometry></collision>
  </link>
  <joint name="stereo_right_joint" type="fixed">
    <parent link="head_link"/>
    <child link="stereo_right_link"/>
    <origin xyz="0.12 -0.05 0.02"/>
  </joint>
  <link name="stereo_right_optical_frame"/>
  <joint name="stereo_right_optical_joint" type="fixed">
    <parent link="stereo_right_link"/>
    <child link="stereo_right_optical_frame"/>
    <origin rpy="-1.5708 0 -1.5708"/>
  </joint>
  <link name="rear_link">
    <visual><geometry><cylinder radius="0.01" length="0.02"/></geometry><material name="lens"/></visual>
    <collision><geometry><cylinder radius="0.01" length="0.02"/></geometry></collision>
  </link>
  <joint name="rear_joint" type="fixed">
    <parent link="head_link"/>
    <child link="rear_link"/>
    <origin xyz="0 0 0.04" rpy="0 0 3.1416"/>
  </joint>
  <link name="rear_optical_frame"/>
  <joint name="rear_optical_joint" type="fixed">
    <parent link="rear_link"/>
    <child link="rear_optical_frame"/>
    <origin rpy="-1.5708 0 -1.5708"/>
  </joint>
</robot>
