# The link test's cameras under emulation (the V4L2 test machine: qemu TCG, about 10x
# slower CPU): config/cameras.yaml with smaller frames and rates, the one place where
# the video part of the link test is allowed to differ from the robot. Formats and
# bitrates are the robot's. On real hardware run_link_test uses config/cameras.yaml
# itself (LINK_TEST_LIMITS=strict).
#   robot (config/cameras.yaml)          here
#   front_zoom YUYV 1280x720@50 -> 960x540@25, 2000 kbit/s   YUYV 160x120@5 -> @5, 2000 kbit/s
#   stereo, rear GRBG 744x480@30 -> @15, 1000/1000/800 kbit/s GRBG 160x120@5 -> @5, same
front_zoom:
  driver: {camera_name: front_zoom, frame_id: front_zoom_optical_frame, pixel_format: YUYV, width: 160, height: 120,
           fps: 5, buffers: 4, lazy: true, reconnect_interval: 1.0}
  streamer: {bitrate: 2000, max_fps: 5, keyframe_interval: 1.0}
stereo:
  left:
    driver: {camera_name: stereo_left, frame_id: stereo_left_optical_frame, pixel_format: GRBG, width: 160,
             height: 120, fps: 5, buffers: 4, lazy: true, reconnect_interval: 1.0}
    streamer: {bitrate: 1000, max_fps: 5, keyframe_interval: 1.0}
  right:
    driver: {camera_name: stereo_right, frame_id: stereo_right_optical_frame, pixel_format: GRBG, width: 160,
             height: 120, fps: 5, buffers: 4, lazy: true, reconnect_interval: 1.0}
    streamer: {bitrate: 1000, max_fps: 5, keyframe_interval: 1.0}
rear:
  driver: {camera_name: rear, frame_id: rear_optical_frame, pixel_format: GRBG, width: 160, height: 120, fps: 5,
           buffers: 4, lazy: true, reconnect_interval: 1.0}
  streamer: {bitrate: 800, max_fps: 5, keyframe_interval: 1.0}
