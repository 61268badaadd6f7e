<!-- Rectification of one camera, in its namespace (beside image_raw, image_mono,
     image_color and camera_info), with Debian's image_proc/rectify nodelets loaded into
     `manager`: image_mono -> image_rect and image_color -> image_rect_color, image_proc's
     names. Both are lazy: they subscribe only while someone subscribes to them, and
     the camera converts image_mono / image_color only then.
     The camera driver publishes image_mono and image_color itself, so image_proc's
     debayer is not needed on the robot; debayer:=true runs it for other sources
     (stream_client on the operator's machine, a bag). A camera without a calibration publishes a zero K; image_proc then
     logs "camera is uncalibrated" and publishes no image_rect. -->
<launch>
  <arg name="manager" default="/camera_manager" doc="the nodelet manager, globally qualified (default: the robot's cameras' manager)"/>
  <arg name="interpolation" default="1" doc="0 nearest, 1 linear, 2 cubic, 4 lanczos4 (image_proc's RectifyConfig)"/>
  <arg name="debayer" default="false"
       doc="true: image_proc/debayer makes image_mono and image_color from image_raw (for sources other than our camera driver: stream_client, a bag)"/>
  <node if="$(arg debayer)" pkg="nodelet" type="nodelet" name="debayer" args="load image_proc/debayer $(arg manager) --no-bond"/>
  <node pkg="nodelet" type="nodelet" name="rectify_mono" args="load image_proc/rectify $(arg manager) --no-bond">
    <param name="interpolation" value="$(arg interpolation)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="rectify_color" args="load image_proc/rectify $(arg manager) --no-bond">
    <remap from="image_mono" to="image_color"/>
    <remap from="image_rect" to="image_rect_color"/>
    <param name="interpolation" value="$(arg interpolation)"/>
  </node>
</launch>
