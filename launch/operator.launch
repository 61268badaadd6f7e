<!-- On the operator's machine: the teleop GUI, against the robot's ROS master
     (ROS_MASTER_URI=http://<robot>:11311, and ROS_IP or ROS_HOSTNAME set on both
     machines; docs/operator.md, "Multi-machine set-up"). A game pad plugged in (evdev) drives
     too, with the dead-man on LB; gamepad:=false ignores pads. -->
<launch>
  <arg name="cmd_vel_topic" default="/gui_vel" doc="the bridge's gui source; the pad, the joints and the gripper beside it"/>
  <arg name="telemetry_topic" default="/telemetry"/>
  <arg name="gamepad" default="true" doc="read a game pad (hot-pluggable)"/>
  <arg name="gamepad_device" default="" doc="an evdev path; empty: the first pad found"/>
  <arg name="auth_file" default="" doc="a user:password line (chmod 600) for the RTSP views' digest authentication; empty: none"/>
  <node pkg="servosila_engineer" type="teleop_gui" name="teleop_gui" output="screen" required="true">
    <!-- The joints' ranges for the arm panel's bars, as the bridge has them. -->
    <rosparam command="load" file="$(find servosila_engineer)/config/teleop.yaml"/>
    <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
    <param name="telemetry_topic" value="$(arg telemetry_topic)"/>
    <param name="gamepad" value="$(arg gamepad)"/>
    <param name="gamepad_device" value="$(arg gamepad_device)"/>
    <param name="auth_file" value="$(arg auth_file)"/>
  </node>
</launch>
