"""The field's file formats, read into and written from the project's conventions.

* a **pose table**: one row per image, ``name``, ``camera`` and the pose as the raw layout's
  ``metadata.csv`` holds it: camera centre ``x, y, z`` and the quaternion ``qw, qx, qy, qz`` of
  ``R_wc`` (camera → world, scalar first, ``qw >= 0``), camera axes as OpenCV's;
* a **camera entry**: ``{model, width, height, <parameter>: value, ...}``, the parameters named
  as COLMAP names them (PINHOLE: ``fx, fy, cx, cy``, as the raw layout's ``cameras.json``;
  SIMPLE_RADIAL: ``f, cx, cy, k``; RADIAL: ``f, cx, cy, k1, k2``; OPENCV: ``fx, fy, cx, cy, k1,
  k2, p1, p2``), in COLMAP's pixel convention (the top-left pixel's corner at (0, 0)); distortion
  is kept, never undistorted away.

Modules: ``colmap_model`` (a COLMAP reference model, binary or text), ``nvm`` (VisualSFM's
NVM_V3), ``query_list`` (a benchmark's query list with intrinsics), ``poses_file`` (the
benchmark's submission file, world → camera, and its evaluation) and ``hloc_h5`` (hloc's
``features.h5``, ``matches.h5`` and ``pairs-*.txt``).
"""
