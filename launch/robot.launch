<!-- On the robot's computer: the four cameras (cameras.launch), the teleop bridge
     (teleop.launch) and the robot model (urdf/servosila_engineer.urdf on
     robot_description, robot_state_publisher turning the bridge's joint_states into
     tf). Operators connect with operator.launch from their own machine (README,
     "multi-machine set-up"); launch/rviz.launch shows the model there. -->
<launch>
  <arg name="robot_address" default="10.42.0.1" doc="the robot controller's address, as the bridge sees it"/>
  <arg name="cameras" default="true" doc="false: the bridge only (no camera devices)"/>
  <include if="$(arg cameras)" file="$(find servosila_engineer)/launch/cameras.launch"/>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="$(arg robot_address)"/>
  </include>
  <param name="robot_description" textfile="$(find servosila_engineer)/urdf/servosila_engineer.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>
</launch>
