# The paper: a map per feature configuration of night_pipeline.mapping.features.CONFS.
mapping:
  features: [sift, sift_dark, sift_hloc, orb, aliked_lightglue, disk_lightglue]
