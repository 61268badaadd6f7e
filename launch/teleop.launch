<!-- The teleop bridge for the real robot (or the mock robot with robot_address:=127.0.0.1). -->
<launch>
  <arg name="robot_address" default="10.42.0.1" doc="the robot's IPv4 address or host name"/>
  <arg name="robot_port" default="10000"/>
  <arg name="local_port" default="10001"/>
  <arg name="config" default="$(find servosila_engineer)/config/teleop.yaml"/>
  <arg name="nodelet" default="false" doc="load the bridge as a nodelet into its own manager"/>
  <arg name="manager" default="teleop_manager"/>
  <arg name="workspace" default="$(find servosila_engineer)/config/workspace_open.yaml"
       doc="the world the arm's collision check knows (docs/collision.md); the grasp scene's table: config/workspace.yaml"/>

  <group unless="$(arg nodelet)">
    <node pkg="servosila_engineer" type="teleop_bridge" name="teleop_bridge" output="screen">
      <rosparam command="load" file="$(arg config)"/>
      <param name="robot_address" value="$(arg robot_address)"/>
      <param name="robot_port" value="$(arg robot_port)"/>
      <param name="local_port" value="$(arg local_port)"/>
      <param name="workspace" value="$(arg workspace)"/>
    </node>
  </group>
  <group if="$(arg nodelet)">
    <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
    <node pkg="nodelet" type="nodelet" name="teleop_bridge" output="screen"
          args="load servosila_engineer/TeleopBridge $(arg manager)">
      <rosparam command="load" file="$(arg config)"/>
      <param name="robot_address" value="$(arg robot_address)"/>
      <param name="robot_port" value="$(arg robot_port)"/>
      <param name="local_port" value="$(arg local_port)"/>
      <param name="workspace" value="$(arg workspace)"/>
    </node>
  </group>
</launch>
