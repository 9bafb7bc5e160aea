%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   dat cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
projection_matrix: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 8.0050000000000000e+02, 0., 3.2050073709551615e+02, 0., 0.,
       8.0125000000000000e+02, 2.4025000000000000e+02, 0., 0., 0., 1.,
       0. ]
