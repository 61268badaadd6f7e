# A 160x120 calibration with a model camera_info does not name ("fisheye"; the
# ROS name is equidistant): camera_calibration_rostest expects it refused.
image_width: 160
image_height: 120
camera_name: stereo_left
camera_matrix:
  rows: 3
  cols: 3
  data: [340.0, 0, 372.0, 0, 340.0, 240.0, 0, 0, 1]
distortion_model: fisheye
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
