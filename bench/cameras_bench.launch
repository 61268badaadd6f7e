<!-- launch/cameras.launch with the V4L2 test machine's emulation allowances (as in
     test/v4l2/cameras_four.test): formats, sizes and rates as configured. -->
<launch>
  <include file="$(find servosila_engineer)/launch/cameras.launch"/>
  <rosparam>
    front_zoom: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}
    stereo: {left: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}, right: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}}
    rear: {driver: {buffers: 8, stall_timeout: 1.0, realtime_priority: 10}}
  </rosparam>
</launch>
