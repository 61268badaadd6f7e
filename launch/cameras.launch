<!-- The robot's four cameras in one nodelet manager (config/cameras.yaml). -->
<launch>
  <arg name="front_zoom_device" default="/dev/video0"/>
  <arg name="stereo_left_device" default="/dev/video1"/>
  <arg name="stereo_right_device" default="/dev/video2"/>
  <arg name="rear_device" default="/dev/video3"/>
  <arg name="config" default="$(find servosila_engineer)/config/cameras.yaml"/>
  <arg name="manager" default="camera_manager"/>

  <rosparam command="load" file="$(arg config)"/>
  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
  <group ns="front_zoom">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg front_zoom_device)"/>
    </node>
  </group>
  <group ns="stereo/left">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg stereo_left_device)"/>
    </node>
  </group>
  <group ns="stereo/right">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg stereo_right_device)"/>
    </node>
  </group>
  <group ns="rear">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg rear_device)"/>
    </node>
  </group>
</launch>
