# A plumb_bob calibration of a 744x480 camera (the stereo pair's size), in the
# layout camera_calibration_parsers writes: camera_calibration_rostest loads it into
# a 160x120 camera, which must refuse it.
image_width: 744
image_height: 480
camera_name: stereo_left
camera_matrix:
  rows: 3
  cols: 3
  data: [340.0, 0, 372.0, 0, 340.0, 240.0, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.08, 0.0001, -0.0002, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [300.0, 0, 370.0, 0, 0, 300.0, 240.0, 0, 0, 0, 1, 0]
