%YAML:1.0
---
# Front (docking) camera of the simulated Girona 500, OpenCV calibration format.
# 640 x 480 [paper: camera resolution 640x480]. Intrinsics: no published
# calibration of the vehicle's front camera exists, so these are [assumption]:
# fx = fy = 580 px gives a 57.8 deg horizontal field of view in water (a
# ~75 deg in-air lens behind a flat port, refraction factor 1.33); principal
# point at the image centre; a mild barrel distortion typical of such ports.
# The simulator renders with exactly this model (tests check corners project
# to sub-pixel), so perception can use this file as its calibration.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 580., 0., 319.5, 0., 580., 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.12, 0.03, 0., 0., 0. ]
