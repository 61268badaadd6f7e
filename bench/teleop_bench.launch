<!-- bench/run: teleop_bridge against teleop_bench, which plays the robot. -->
<launch>
  <arg name="n" default="1000"/>
  <arg name="runs" default="3"/>
  <arg name="cpu_seconds" default="10"/>
  <node pkg="servosila_engineer" type="teleop_bridge" name="teleop_bridge">
    <rosparam command="load" file="$(find servosila_engineer)/config/teleop.yaml"/>
    <param name="robot_address" value="127.0.0.1"/>
    <param name="robot_port" value="16000"/>
    <param name="local_port" value="16001"/>
  </node>
  <node pkg="servosila_engineer" type="teleop_bench" name="teleop_bench" output="screen" required="true">
    <param name="robot_port" value="16000"/>
    <param name="n" value="$(arg n)"/>
    <param name="runs" value="$(arg runs)"/>
    <param name="cpu_seconds" value="$(arg cpu_seconds)"/>
  </node>
</launch>
