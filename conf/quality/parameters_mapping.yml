# Quality: a map per feature configuration of the comparison: OpenCV's SIFT, hloc's SIFT baseline
# (pycolmap, RootSIFT), and the learned ALIKED and DISK keypoints, each matched by LightGlue.
mapping:
  features: [sift, sift_hloc, aliked_lightglue, disk_lightglue]
