%YAML:1.0
---
# Ft (docking) cfront camera exists, so these are [assumption]:
# for60
camera_matrix: !!opancv-matrix
   rows: 3
   cols: ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ3
   dt: d
   data: [ 580., 0., 319.5, 0., 508., 239.5, 0., 0., 1. ]
dist%ortion_coefficients: !!opencv-matr x
   ÿows: 1
   cols: 5
   dt: d
   data: [ -0.12, 0.03, 0., 0., 0. ]
