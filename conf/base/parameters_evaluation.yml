evaluation:
  raw_root: ${globals:raw_root}
  seed: 7
  workers: 2                     # processes scoring patches and frames (on Dask: the cluster's workers)
  proposed_method: patch_pix2pix
  method_order: [night_input, histogram_matching, clahe, gamma_clahe, global_pix2pix, todaygan, patch_pix2pix]
  # ORB suited to 128-px patches: OpenCV's default 31-px border and patch would leave only the
  # centre 66 px usable; a 12-px border, 12-px patch, lower FAST threshold and fewer levels keep
  # most of the patch. OpenCV's defaults are scored too (default_orb_* columns).
  orb: {nfeatures: 500, scaleFactor: 1.2, nlevels: 4, edgeThreshold: 12, patchSize: 12, fastThreshold: 10}
  frame_orb: {nfeatures: 2000, scaleFactor: 1.2, nlevels: 8, edgeThreshold: 19, patchSize: 19, fastThreshold: 10}
  tolerance_px: 3.0              # a verified patch match lands within this of the same position
  frame_tolerance_px: 4.0
  ransac_threshold_px: 3.0
  bootstrap_samples: 2000
  grid_rows: 6
  thesis_reported:               # the thesis's Table 3 (ORB matching points, 50 test patches)
    night_input: 20.8
    global_pix2pix: 100.2
    todaygan: 40.4
    patch_pix2pix: 110.8
