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
  <class name="servosila_engineer/SimCamera" type="servosila_engineer::SimCameraNodelet"
         base_class_type="nodelet::Nodelet">
    <description>The thesis's grasp scene rendered off-screen (OSMesa): image_raw, camera_info, grasp_truth; ~set_scene; optionally YUYV into a V4L2 output device.</description>
  </class>
  <class name="servosila_engineer/GraspEstimator" type="servosila_engineer::GraspEstimatorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Gripper poses from camera images: hue segmentation, 7 shape descriptors, the trained MLP (grasp_pose, grasp_descriptors, ~debug_image).</description>
  </class>
  <class name="servosila_engineer/VideoStreamer" type="servosila_engineer::VideoStreamerNodelet"
         base_class_type="nodelet::Nodelet">
    <description>A camera's image_raw as H.264 over RTSP (gst-rtsp-server), capture stamps carried per frame, lazy: subscribes only while a client watches.</description>
  </class>
  <class name="servosila_engineer/StreamClient" type="servosila_engineer::StreamClientNodelet"
         base_class_type="nodelet::Nodelet">
    <description>An RTSP camera stream (~url) back into image_raw (rgb8) + camera_info, stamped with the capture time; reconnects by itself.</description>
  </class>
  <class name="servosila_engineer/GamepadTeleop" type="servosila_engineer::GamepadTeleopNodelet"
         base_class_type="nodelet::Nodelet">
    <description>An Xbox 360 or compatible pad (evdev, hot-pluggable) with a dead-man: cmd_vel, joint_velocity_cmd, gripper_cmd, headlight.</description>
  </class>
  <class name="servosila_engineer/Disparity" type="servosila_engineer::DisparityNodelet"
         base_class_type="nodelet::Nodelet">
    <description>stereo_image_proc's disparity (same topics and parameters), the left and right frames paired by capture stamp within ~max_stereo_skew; lazy; pairing statistics on diagnostics.</description>
  </class>
  <class name="servosila_engineer/PointCloud2" type="servosila_engineer::PointCloud2Nodelet"
         base_class_type="nodelet::Nodelet">
    <description>stereo_image_proc's point_cloud2 (same topics): points2 (x, y, z, rgb; NaN where no disparity) from disparity and left/image_rect_color matched by their (left) stamp; lazy.</description>
  </class>
  <class name="servosila_engineer/GraspExecutor" type="servosila_engineer::GraspExecutorNodelet"
         base_class_type="nodelet::Nodelet">
    <description>Grasp poses -> the arm: IK on the URDF's chain, pre-grasp, approach, close, lift, through joint_velocity_cmd and gripper_cmd, closed on joint_states (~grasp, ~grasp_seen, ~home, ~cancel).</description>
  </class>
</library>
