# The robot's four cameras (launch/cameras.launch loads this file as it is: each
# <namespace>/driver map holds the private parameters of one servosila_engineer/Camera
# nodelet; see README.md, "camera"). The devices are launch arguments.
front_zoom:
  driver:
    camera_name: front_zoom
    frame_id: front_zoom_optical_frame
    pixel_format: YUYV          # published as yuv422_yuy2 (encoding: yuv422 gives the lab's old name)
    width: 1280
    height: 720
    fps: 50
    buffers: 4
    lazy: true
    time_offset: 0.0
    reconnect_interval: 1.0
stereo:
  left:
    driver:
      camera_name: stereo_left
      frame_id: stereo_left_optical_frame
      pixel_format: GRBG          # bayer_grbg8
      width: 744
      height: 480
      fps: 30
      buffers: 4
      lazy: true
      time_offset: 0.0
      reconnect_interval: 1.0
  right:
    driver:
      camera_name: stereo_right
      frame_id: stereo_right_optical_frame
      stereo_peer: left           # "stereo skew" diagnostics against /stereo/left (same nodelet manager)
      pixel_format: GRBG
      width: 744
      height: 480
      fps: 30
      buffers: 4
      lazy: true
      time_offset: 0.0
      reconnect_interval: 1.0
rear:
  driver:
    camera_name: rear
    frame_id: rear_optical_frame
    pixel_format: GRBG
    width: 744
    height: 480
    fps: 30
    buffers: 4
    lazy: true
    time_offset: 0.0
    reconnect_interval: 1.0
