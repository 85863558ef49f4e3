# Quality: a map per feature configuration of the comparison: OpenCV's SIFT, hloc's SIFT baseline
# (pycolmap, RootSIFT), and learned ALIKED keypoints at the size a 2-core CPU affords
# (aliked_nn_fast: 320 px, 512 keypoints, mutual nearest neighbours). ALIKED / DISK + LightGlue
# (aliked_lightglue, disk_lightglue) are in conf/paper: LightGlue costs ~1 CPU-s a query-map pair
# (benchmarks/results/feature_cost.json), and this profile's ~1,400 query images x k = 20 x three
# retrievals would take ~8 h of CPU per LightGlue map (estimate, not run).
mapping:
  features: [sift, sift_hloc, aliked_nn_fast]
