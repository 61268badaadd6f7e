<!-- On the robot's computer: the four cameras (cameras.launch) and the teleop bridge
     (teleop.launch). Operators connect with operator.launch from their own machine
     (README, "multi-machine set-up"). -->
<launch>
  <arg name="robot_address" default="10.42.0.1" doc="the robot controller's address, as the bridge sees it"/>
  <arg name="cameras" default="true" doc="false: the bridge only (no camera devices)"/>
  <include if="$(arg cameras)" file="$(find servosila_engineer)/launch/cameras.launch"/>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="$(arg robot_address)"/>
  </include>
</launch>
