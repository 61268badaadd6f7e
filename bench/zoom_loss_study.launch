<!-- bench/zoom_loss_study: the four cameras as test/v4l2/cameras_four.test runs them
     (launch/cameras.launch, 8 buffers, real-time capture threads, an ImageStats nodelet
     in the cameras' manager), without the test. -->
<launch>
  <arg name="front_zoom_device" default="/dev/video0"/>
  <include file="$(find servosila_engineer)/launch/cameras.launch">
    <arg name="front_zoom_device" value="$(arg front_zoom_device)"/>
  </include>
  <rosparam>
    front_zoom: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}
    stereo: {left: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}, right: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}}
    rear: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}
  </rosparam>
  <node pkg="nodelet" type="nodelet" name="image_stats" args="load servosila_engineer/ImageStats /camera_manager --no-bond">
    <rosparam param="topics">[/front_zoom/image_raw, /stereo/left/image_raw, /stereo/right/image_raw, /rear/image_raw]</rosparam>
    <param name="test_pattern" value="true"/>
    <param name="check_every" value="0"/>
  </node>
</launch>
