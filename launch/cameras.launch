<!-- The robot's four cameras in one nodelet manager (config/cameras.yaml), each with
     its RTSP streamer in the same manager (frames reach it without a copy); the
     streams are lazy: a camera streams only while someone watches it. -->
<launch>
  <arg name="front_zoom_device" default="/dev/video0"/>
  <arg name="stereo_left_device" default="/dev/video1"/>
  <arg name="stereo_right_device" default="/dev/video2"/>
  <arg name="rear_device" default="/dev/video3"/>
  <arg name="config" default="$(find servosila_engineer)/config/cameras.yaml"/>
  <arg name="manager" default="camera_manager"/>
  <arg name="streams" default="true" doc="an RTSP streamer per camera (H.264, rtsp://ROBOT:stream_port/front_zoom, ...)"/>
  <arg name="stream_port" default="8554"/>
  <arg name="stream_address" default="0.0.0.0" doc="the interface the RTSP server binds (0.0.0.0: all)"/>
  <arg name="stream_auth_file" default="" doc="htdigest file (htdigest -c FILE servosila_engineer USER; chmod 600) or user:password lines for RTSP digest authentication; empty: none"/>
  <arg name="rectify" default="true" doc="image_rect and image_rect_color in each camera's namespace (image_proc/rectify, lazy)"/>
  <arg name="stereo" default="true" doc="/stereo/disparity and /stereo/points2 from the pair (launch/stereo.launch, lazy)"/>

  <rosparam command="load" file="$(arg config)"/>
  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
  <group ns="front_zoom">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg front_zoom_device)"/>
    </node>
    <node if="$(arg streams)" pkg="nodelet" type="nodelet" name="streamer"
          args="load servosila_engineer/VideoStreamer /$(arg manager)" output="screen">
      <param name="port" value="$(arg stream_port)"/>
      <param name="address" value="$(arg stream_address)"/>
      <param name="auth_file" value="$(arg stream_auth_file)"/>
    </node>
    <include if="$(arg rectify)" file="$(find servosila_engineer)/launch/rectify.launch">
      <arg name="manager" value="/$(arg manager)"/>
    </include>
  </group>
  <group ns="stereo/left">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg stereo_left_device)"/>
    </node>
    <node if="$(arg streams)" pkg="nodelet" type="nodelet" name="streamer"
          args="load servosila_engineer/VideoStreamer /$(arg manager)" output="screen">
      <param name="port" value="$(arg stream_port)"/>
      <param name="address" value="$(arg stream_address)"/>
      <param name="auth_file" value="$(arg stream_auth_file)"/>
    </node>
    <!-- stereo:=false: the pair's namespaces still get image_rect and image_rect_color. -->
    <include if="$(eval arg('rectify') and not arg('stereo'))" file="$(find servosila_engineer)/launch/rectify.launch">
      <arg name="manager" value="/$(arg manager)"/>
    </include>
  </group>
  <group ns="stereo/right">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg stereo_right_device)"/>
    </node>
    <node if="$(arg streams)" pkg="nodelet" type="nodelet" name="streamer"
          args="load servosila_engineer/VideoStreamer /$(arg manager)" output="screen">
      <param name="port" value="$(arg stream_port)"/>
      <param name="address" value="$(arg stream_address)"/>
      <param name="auth_file" value="$(arg stream_auth_file)"/>
    </node>
    <!-- stereo:=false: the pair's namespaces still get image_rect and image_rect_color. -->
    <include if="$(eval arg('rectify') and not arg('stereo'))" file="$(find servosila_engineer)/launch/rectify.launch">
      <arg name="manager" value="/$(arg manager)"/>
    </include>
  </group>
  <group ns="rear">
    <node pkg="nodelet" type="nodelet" name="driver" args="load servosila_engineer/Camera /$(arg manager)" output="screen">
      <param name="device" value="$(arg rear_device)"/>
    </node>
    <node if="$(arg streams)" pkg="nodelet" type="nodelet" name="streamer"
          args="load servosila_engineer/VideoStreamer /$(arg manager)" output="screen">
      <param name="port" value="$(arg stream_port)"/>
      <param name="address" value="$(arg stream_address)"/>
      <param name="auth_file" value="$(arg stream_auth_file)"/>
    </node>
    <include if="$(arg rectify)" file="$(find servosila_engineer)/launch/rectify.launch">
      <arg name="manager" value="/$(arg manager)"/>
    </include>
  </group>
  <!-- The pair's rectification, disparity and cloud, on this manager; the driver
       publishes image_mono and image_color itself (no debayer). -->
  <include if="$(arg stereo)" file="$(find servosila_engineer)/launch/stereo.launch">
    <arg name="manager" value="/$(arg manager)"/>
    <arg name="debayer" value="false"/>
  </include>
</launch>
