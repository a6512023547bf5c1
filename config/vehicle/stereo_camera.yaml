%YAML:1.0
---
# Down-looking stereo pair (left = camera 1, right = camera 2), OpenCV
# stereoCalibrate / stereoRectify convention: p_right = R * p_left + T, metres.
# Modelled on the Point Grey Bumblebee2 BB2-03S2 [data sheet: 640 x 480,
# 1/3" CCD with 7.4 um pixels, 12 cm baseline, 2.5 mm lens option]:
# f = 2.5 mm / 7.4 um = 338 px in air, x 1.33 behind a flat port in water
# = 450 px [assumption: refraction factor of a flat port]. The pair is
# published rectified, as the Bumblebee2 / Triclops pipeline delivers it, so
# D1 = D2 = 0 and R = I. Baseline 0.12 m along x of the left camera [BB2].
image_width: 640
image_height: 480
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 450., 0., 319.5, 0., 450., 239.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 450., 0., 319.5, 0., 450., 239.5, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -0.12, 0., 0. ]
