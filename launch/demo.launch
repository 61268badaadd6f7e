<!-- The headless demo: mock robot + teleop bridge + a scripted square drive. -->
<launch>
  <arg name="side" default="1.0" doc="m"/>
  <arg name="nodelet" default="false"/>
  <include file="$(find servosila_engineer)/launch/mock_robot.launch">
    <arg name="telemetry_period" value="1.0"/>
  </include>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="127.0.0.1"/>
    <arg name="nodelet" value="$(arg nodelet)"/>
  </include>
  <node pkg="servosila_engineer" type="square_drive" name="square_drive" output="screen" required="true">
    <param name="side" value="$(arg side)"/>
  </node>
</launch>
