%YAML:1.0
---
# Front camera of the vehicle, OpenCV calibration format (cv::FileStorage).
# Nominal values, not a calibration of a real unit: 640x480, ~62 deg
# horizontal field of view behind a flat port (the paper's camera resolution);
# mild barrel distortion typical of a flat underwater port.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 530., 0., 320., 0., 530., 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.12, 0.05, 0., 0., 0. ]
