# A malformed calibration (an unclosed list): camera_calibration_rostest expects it refused.
image_width: 160
image_height: 120
camera_matrix:
  rows: 3
  cols: 3
  data: [340.0, 0, 80.0, 0, 340.0
