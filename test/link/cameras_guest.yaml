# The link test's cameras under emulation (the V4L2 test machine: qemu TCG, about 10x
# slower CPU): config/cameras.yaml with smaller frames, rates and bitrates, the one
# place where the video part of the link test is allowed to differ from the robot.
# Formats are the robot's. On real hardware run_link_test uses config/cameras.yaml
# itself (LINK_TEST_LIMITS=strict).
#   robot (config/cameras.yaml)                                here
#   front_zoom YUYV 1280x720@50 -> 960x540@25, 2000 kbit/s     YUYV 160x120@3 -> @3, 500 kbit/s
#   stereo GRBG 744x480@30 -> @15, 1000 kbit/s each             GRBG 160x120@3 -> @3, 250 kbit/s
#   rear GRBG 744x480@30 -> @15, 800 kbit/s                     GRBG 160x120@3 -> @3, 200 kbit/s
# Why, measured in the guest (run_link_test's "CPU in" lines, % of one of its two cores):
#  - 320x240 at 10 fps captured, 5 streamed: the guest decoded 2-3 fps of 5;
#  - 160x120 at 5 fps with the robot's bitrates (2.4 Mbit/s sent): 160-197 %, and in
#    each of three runs every stream stalled for 1-3 s at the same moment in one phase
#    (latency up to 0.8-2.8 s) while cmd_vel crossed the same link on time;
#  - a quarter of the bitrates (1.06 Mbit/s): 142-177 %; two runs passed, the third
#    had a 0.8 s stall of everything (cmd_vel p99 334 ms on the poor profile);
#  - and 3 fps (with qemu's translation cache at 2 GiB, scripts/v4l2-guest): see
#    test/link/README.md for the runs.
# The link test's four stream_clients (not a camera's setting; cameras.launch loads
# it as a harmless parameter): their jitter buffer, 200 ms with config/cameras.yaml.
# The guest's encoders and decoders add 100-300 ms of their own (p50 capture to
# decoded), so a packet resent after a NACK would arrive after a 200 ms buffer had
# given up on it.
link_test_client_latency: 500
front_zoom:
  driver: {camera_name: front_zoom, frame_id: front_zoom_optical_frame, pixel_format: YUYV, width: 160, height: 120,
           fps: 3, buffers: 4, lazy: true, reconnect_interval: 1.0}
  streamer: {bitrate: 500, max_fps: 3, keyframe_interval: 1.0}
stereo:
  left:
    driver: {camera_name: stereo_left, frame_id: stereo_left_optical_frame, pixel_format: GRBG, width: 160,
             height: 120, fps: 3, buffers: 4, lazy: true, reconnect_interval: 1.0}
    streamer: {bitrate: 250, max_fps: 3, keyframe_interval: 1.0}
  right:
    driver: {camera_name: stereo_right, frame_id: stereo_right_optical_frame, pixel_format: GRBG, width: 160,
             height: 120, fps: 3, buffers: 4, lazy: true, reconnect_interval: 1.0}
    streamer: {bitrate: 250, max_fps: 3, keyframe_interval: 1.0}
rear:
  driver: {camera_name: rear, frame_id: rear_optical_frame, pixel_format: GRBG, width: 160, height: 120, fps: 3,
           buffers: 4, lazy: true, reconnect_interval: 1.0}
  streamer: {bitrate: 200, max_fps: 3, keyframe_interval: 1.0}
