<!-- Stereo depth from a free-running pair, with stereo_image_proc's topics and parameters:
     in `ns` (from the root; left/ and right/ beneath it, each with camera_info and image_raw,
     or image_mono and image_color with debayer:=false), per side image_proc's debayer
     (optional) and rectify (launch/rectify.launch: image_rect, image_rect_color), then
     servosila_engineer/Disparity (disparity) and servosila_engineer/PointCloud2 (points2).
     The left and right frames are paired by capture stamp within max_stereo_skew (seconds);
     the pairing statistics are on /diagnostics ("<ns>/disparity: stereo pairing").
     Everything is lazy: nothing is computed, and nothing subscribes to the cameras, while
     nobody subscribes to disparity or points2 (or the rectified images).
     The defaults cover 0.5 m .. 10 m on the lab's rig (fx about 340 px, baseline 0.218 m:
     148 px of disparity at 0.5 m, 7.4 px at 10 m): a search of 0..159 px, i.e. from 0.47 m.
     The price of the range: the leftmost min_disparity + disparity_range +
     correlation_window_size/2 - 1 columns (166 px) have no disparity. -->
<launch>
  <arg name="ns" default="stereo" doc="the pair's namespace, from the root"/>
  <arg name="manager" default=""
       doc="a nodelet manager to load into, globally qualified (/camera_manager); empty: start NS/stereo_manager"/>
  <arg name="debayer" default="true"
       doc="image_proc/debayer per side, image_raw to image_mono and image_color (false: the camera driver publishes them)"/>
  <arg name="max_stereo_skew" default="0.02"
       doc="s: the largest capture stamp difference of a pair; just over half a frame at 30 fps, so a free-running pair always pairs"/>
  <arg name="queue_size" default="5" doc="subscriber queues, and the most frames that wait for a partner per side"/>
  <arg name="cloud_queue_size" default="30"
       doc="point_cloud2: the colour images kept for their disparity, which comes one disparity computation later (30: 1 s at 30 fps)"/>
  <arg name="interpolation" default="1" doc="rectification: 0 nearest, 1 linear, 2 cubic, 4 lanczos4"/>
  <!-- stereo_image_proc's DisparityConfig (dynamic_reconfigure on NS/disparity); its defaults but the range -->
  <arg name="stereo_algorithm" default="0" doc="0 StereoBM, 1 StereoSGBM"/>
  <arg name="prefilter_size" default="9"/>
  <arg name="prefilter_cap" default="31"/>
  <arg name="correlation_window_size" default="15"/>
  <arg name="min_disparity" default="0" doc="px: 0 sees to infinity"/>
  <arg name="disparity_range" default="160" doc="px, a multiple of 16: 0..159 px is 0.47 m .. infinity on the lab's rig"/>
  <arg name="uniqueness_ratio" default="15.0"/>
  <arg name="texture_threshold" default="10"/>
  <arg name="speckle_size" default="100"/>
  <arg name="speckle_range" default="4"/>
  <arg name="fullDP" default="false"/>
  <arg name="P1" default="200.0"/>
  <arg name="P2" default="400.0"/>
  <arg name="disp12MaxDiff" default="0"/>

  <arg name="ns_abs" value="$(eval '/' + arg('ns').strip('/'))"/>
  <arg name="own_manager" value="$(eval arg('manager') == '')"/>
  <arg name="manager_name" value="$(eval arg('manager') if arg('manager') else arg('ns_abs') + '/stereo_manager')"/>

  <group ns="$(arg ns_abs)">
    <node if="$(arg own_manager)" pkg="nodelet" type="nodelet" name="stereo_manager" args="manager" output="screen"/>
    <group ns="left">
      <node if="$(arg debayer)" pkg="nodelet" type="nodelet" name="debayer"
            args="load image_proc/debayer $(arg manager_name) --no-bond"/>
      <include file="$(find servosila_engineer)/launch/rectify.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="interpolation" value="$(arg interpolation)"/>
      </include>
    </group>
    <group ns="right">
      <node if="$(arg debayer)" pkg="nodelet" type="nodelet" name="debayer"
            args="load image_proc/debayer $(arg manager_name) --no-bond"/>
      <include file="$(find servosila_engineer)/launch/rectify.launch">
        <arg name="manager" value="$(arg manager_name)"/>
        <arg name="interpolation" value="$(arg interpolation)"/>
      </include>
    </group>
    <node pkg="nodelet" type="nodelet" name="disparity" output="screen"
          args="load servosila_engineer/Disparity $(arg manager_name) --no-bond">
      <param name="max_stereo_skew" type="double" value="$(arg max_stereo_skew)"/>
      <param name="queue_size" type="int" value="$(arg queue_size)"/>
      <param name="stereo_algorithm" type="int" value="$(arg stereo_algorithm)"/>
      <param name="prefilter_size" type="int" value="$(arg prefilter_size)"/>
      <param name="prefilter_cap" type="int" value="$(arg prefilter_cap)"/>
      <param name="correlation_window_size" type="int" value="$(arg correlation_window_size)"/>
      <param name="min_disparity" type="int" value="$(arg min_disparity)"/>
      <param name="disparity_range" type="int" value="$(arg disparity_range)"/>
      <param name="uniqueness_ratio" type="double" value="$(arg uniqueness_ratio)"/>
      <param name="texture_threshold" type="int" value="$(arg texture_threshold)"/>
      <param name="speckle_size" type="int" value="$(arg speckle_size)"/>
      <param name="speckle_range" type="int" value="$(arg speckle_range)"/>
      <param name="fullDP" type="bool" value="$(arg fullDP)"/>
      <param name="P1" type="double" value="$(arg P1)"/>
      <param name="P2" type="double" value="$(arg P2)"/>
      <param name="disp12MaxDiff" type="int" value="$(arg disp12MaxDiff)"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="point_cloud2" output="screen"
          args="load servosila_engineer/PointCloud2 $(arg manager_name) --no-bond">
      <param name="queue_size" type="int" value="$(arg cloud_queue_size)"/>
    </node>
  </group>
</launch>
