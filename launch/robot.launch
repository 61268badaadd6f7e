<!-- On the robot's computer: the four cameras (cameras.launch), the teleop bridge
     (teleop.launch) and the robot model (urdf/servosila_engineer.urdf on
     robot_description, robot_state_publisher turning the bridge's joint_states into
     tf). Operators connect with operator.launch from their own machine (docs/operator.md,
     "Multi-machine set-up"); launch/rviz.launch shows the model there.
     The bridge arbitrates three command sources (config/teleop.yaml, docs/safety.md):
     the game pad on joy_vel (priority 100), teleop_gui on gui_vel (90) and autonomy
     (move_base and the like) on cmd_vel (10), each with a 0.5 s timeout; the owner is
     on the latched active_source. Only /teleop_bridge/release releases the e-stop.
     The cameras' RTSP streams (port 8554, all interfaces) need no password unless
     stream_auth_file names an htdigest file (htdigest -c FILE servosila_engineer USER;
     chmod 600 FILE); without one, anyone on the network can watch, and the streamers
     say so at WARN. -->
<launch>
  <arg name="robot_address" default="10.42.0.1" doc="the robot controller's address, as the bridge sees it"/>
  <arg name="cameras" default="true" doc="false: the bridge only (no camera devices)"/>
  <arg name="stream_auth_file" default=""
       doc="htdigest file (realm servosila_engineer, chmod 600) for RTSP digest authentication; empty: none, anyone on the network can watch"/>
  <include if="$(arg cameras)" file="$(find servosila_engineer)/launch/cameras.launch">
    <arg name="stream_auth_file" value="$(arg stream_auth_file)"/>
  </include>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="$(arg robot_address)"/>
  </include>
  <param name="robot_description" textfile="$(find servosila_engineer)/urdf/servosila_engineer.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>
</launch>
