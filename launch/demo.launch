<!-- The headless demo: mock robot + teleop bridge + a scripted square drive. -->
<launch>
  <arg name="side" default="1.0" doc="m"/>
  <arg name="nodelet" default="false"/>
  <arg name="robot_port" default="10000" doc="the mock robot's UDP port"/>
  <arg name="local_port" default="10001" doc="the bridge's UDP port"/>
  <include file="$(find servosila_engineer)/launch/mock_robot.launch">
    <arg name="port" value="$(arg robot_port)"/>
    <arg name="telemetry_period" value="1.0"/>
  </include>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="127.0.0.1"/>
    <arg name="robot_port" value="$(arg robot_port)"/>
    <arg name="local_port" value="$(arg local_port)"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
  </include>
  <node pkg="servosila_engineer" type="square_drive" name="square_drive" output="screen" required="true">
    <param name="side" value="$(arg side)"/>
  </node>
</launch>
