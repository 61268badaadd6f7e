<!-- On the operator's machine: the robot's four RTSP camera streams back into ROS, as
     /<ns>/front_zoom/image_raw, /<ns>/stereo/left/image_raw, ... (rgb8 + camera_info,
     stamped with the cameras' capture times), in one nodelet manager. Each client
     connects only while someone subscribes to its topics. -->
<launch>
  <arg name="robot" default="10.42.0.1" doc="the robot computer's address or name"/>
  <arg name="port" default="8554"/>
  <arg name="ns" default="operator"/>
  <arg name="latency" default="50" doc="jitter buffer (ms)"/>
  <arg name="auth_file" default="" doc="user:password for RTSP digest authentication"/>
  <arg name="manager" default="stream_client_manager"/>
  <group ns="$(arg ns)">
    <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
    <group ns="front_zoom">
      <node pkg="nodelet" type="nodelet" name="stream_client" args="load servosila_engineer/StreamClient /$(arg ns)/$(arg manager)" output="screen">
        <param name="url" value="rtsp://$(arg robot):$(arg port)/front_zoom"/>
        <param name="latency" value="$(arg latency)"/>
        <param name="auth_file" value="$(arg auth_file)"/>
      </node>
    </group>
    <group ns="stereo/left">
      <node pkg="nodelet" type="nodelet" name="stream_client" args="load servosila_engineer/StreamClient /$(arg ns)/$(arg manager)" output="screen">
        <param name="url" value="rtsp://$(arg robot):$(arg port)/stereo/left"/>
        <param name="latency" value="$(arg latency)"/>
        <param name="auth_file" value="$(arg auth_file)"/>
      </node>
    </group>
    <group ns="stereo/right">
      <node pkg="nodelet" type="nodelet" name="stream_client" args="load servosila_engineer/StreamClient /$(arg ns)/$(arg manager)" output="screen">
        <param name="url" value="rtsp://$(arg robot):$(arg port)/stereo/right"/>
        <param name="latency" value="$(arg latency)"/>
        <param name="auth_file" value="$(arg auth_file)"/>
      </node>
    </group>
    <group ns="rear">
      <node pkg="nodelet" type="nodelet" name="stream_client" args="load servosila_engineer/StreamClient /$(arg ns)/$(arg manager)" output="screen">
        <param name="url" value="rtsp://$(arg robot):$(arg port)/rear"/>
        <param name="latency" value="$(arg latency)"/>
        <param name="auth_file" value="$(arg auth_file)"/>
      </node>
    </group>
  </group>
</launch>
