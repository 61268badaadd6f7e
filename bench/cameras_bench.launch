<!-- launch/cameras.launch with the V4L2 test machine's emulation allowances (as in
     test/v4l2/cameras_four.test): formats, sizes and rates as configured. -->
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
</launch>
