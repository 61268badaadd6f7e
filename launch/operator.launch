<!-- On the operator's machine: the teleop GUI, against the robot's ROS master
     (ROS_MASTER_URI=http://<robot>:11311, and ROS_IP or ROS_HOSTNAME set on both
     machines; README, "multi-machine set-up"). -->
<launch>
  <arg name="cmd_vel_topic" default="/cmd_vel"/>
  <arg name="telemetry_topic" default="/telemetry"/>
  <node pkg="servosila_engineer" type="teleop_gui" name="teleop_gui" output="screen" required="true">
    <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
    <param name="telemetry_topic" value="$(arg telemetry_topic)"/>
  </node>
</launch>
