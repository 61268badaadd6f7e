<library path="lib/libservosila_engineer_nodelets">
  <class name="servosila_engineer/TeleopBridge" type="servosila_engineer::TeleopBridgeNodelet"
         base_class_type="nodelet::Nodelet">
    <description>cmd_vel to Servosila Engineer UDP control packets; telemetry, joint_states, odom.</description>
  </class>
  <class name="servosila_engineer/Camera" type="servosila_engineer::CameraNodelet" base_class_type="nodelet::Nodelet">
    <description>A V4L2 camera (mmap capture, capture timestamps, lazy): image_raw + camera_info.</description>
  </class>
  <class name="servosila_engineer/ImageStats" type="servosila_engineer::ImageStatsNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Per image topic: rate, capture-to-receipt latency, missing and corrupt test frames (diagnostics).</description>
  </class>
</library>
