# The robot's four cameras (launch/cameras.launch loads this file as it is: each
# <namespace>/driver map holds the private parameters of one servosila_engineer/Camera
# nodelet; see docs/nodes/camera.md). The devices are launch arguments.
# Each <namespace>/streamer map holds the private parameters of that camera's
# servosila_engineer/VideoStreamer (H.264 over RTSP on port 8554, mount = the
# namespace). The four budgets add up to 4.8 Mbit/s of video (about 5 Mbit/s on the
# wire): they fit a poor 6 Mbit/s link with room for control and telemetry.
# Calibration (docs/calibration.md): each camera's file is
# ${ROS_HOME}/camera_info/<camera_name>.yaml; without one the camera publishes its size
# and a zero K (uncalibrated). distortion_model is the lens model its calibration uses.
# 8 buffers each: with zero-copy capture (uvcvideo takes USERPTR) a frame's buffer
# returns to the camera only when every subscriber has let go of it, and the
# streamer and in-process consumers hold a few at a time.
front_zoom:
  driver:
    camera_name: front_zoom
    camera_info_url: file://${ROS_HOME}/camera_info/front_zoom.yaml   # written by set_camera_info (cameracalibrator.py's Commit)
    distortion_model: plumb_bob   # zoom lens: little distortion
    frame_id: front_zoom_optical_frame
    pixel_format: YUYV          # published as yuv422_yuy2, the exact bytes (encoding: yuv422 reorders them to UYVY)
    width: 1280
    height: 720
    fps: 50
    buffers: 8
    lazy: true
    time_offset: 0.0
    reconnect_interval: 1.0
  streamer:
    bitrate: 2000               # kbit/s
    max_fps: 25                 # of the camera's 50
    width: 960                  # downscaled from 1280x720 (height follows: 540)
    height: 0
    keyframe_interval: 1.0      # s: a lost frame is repaired within a second
stereo:
  left:
    driver:
      camera_name: stereo_left
      camera_info_url: file://${ROS_HOME}/camera_info/stereo_left.yaml   # written by set_camera_info (cameracalibrator.py's Commit)
      distortion_model: plumb_bob   # wide-angle; the lab's stereo set-up calibrates plumb_bob with k3 = 0
      frame_id: stereo_left_optical_frame
      pixel_format: GRBG          # bayer_grbg8
      width: 744
      height: 480
      fps: 30
      buffers: 8
      lazy: true
      time_offset: 0.0
      reconnect_interval: 1.0
    streamer:
      bitrate: 1000
      max_fps: 15
      keyframe_interval: 1.0
  right:
    driver:
      camera_name: stereo_right
      camera_info_url: file://${ROS_HOME}/camera_info/stereo_right.yaml   # written by set_camera_info (cameracalibrator.py's Commit)
      distortion_model: plumb_bob   # as stereo_left: the pair is calibrated together
      frame_id: stereo_right_optical_frame
      stereo_peer: left           # "stereo skew" diagnostics against /stereo/left (same nodelet manager)
      pixel_format: GRBG
      width: 744
      height: 480
      fps: 30
      buffers: 8
      lazy: true
      time_offset: 0.0
      reconnect_interval: 1.0
    streamer:
      bitrate: 1000
      max_fps: 15
      keyframe_interval: 1.0
rear:
  driver:
    camera_name: rear
    camera_info_url: file://${ROS_HOME}/camera_info/rear.yaml   # written by set_camera_info (cameracalibrator.py's Commit)
    distortion_model: equidistant   # wide-angle: the fisheye model (cameracalibrator.py: press the CAMERA MODEL button)
    frame_id: rear_optical_frame
    pixel_format: GRBG
    width: 744
    height: 480
    fps: 30
    buffers: 8
    lazy: true
    time_offset: 0.0
    reconnect_interval: 1.0
  streamer:
    bitrate: 800
    max_fps: 15
    keyframe_interval: 1.0
