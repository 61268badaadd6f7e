<!-- bench/zoom_loss_study: the four cameras as test/v4l2/cameras_four.test runs them
     (bench/cameras_bench.launch: launch/cameras.launch with 8 buffers and real-time
     capture threads) and an ImageStats nodelet in the cameras' manager, without the test. -->
<launch>
  <arg name="front_zoom_device" default="/dev/video0"/>
  <include file="$(find servosila_engineer)/bench/cameras_bench.launch">
    <arg name="front_zoom_device" value="$(arg front_zoom_device)"/>
  </include>
  <node pkg="nodelet" type="nodelet" name="image_stats" args="load servosila_engineer/ImageStats /camera_manager --no-bond">
    <rosparam param="topics">[/front_zoom/image_raw, /stereo/left/image_raw, /stereo/right/image_raw, /rear/image_raw]</rosparam>
    <param name="test_pattern" value="true"/>
    <param name="check_every" value="0"/>
  </node>
</launch>
