masking:
  raw_root: ${globals:raw_root}
  # the masking study's classes (its Table 1, and all COCO animals); classes the instance
  # source cannot produce are listed in masking_metrics.json, not an error
  dynamic_classes: [person, bicycle, car, motorcycle, bus, truck, boat, airplane, backpack, handbag,
                    suitcase, umbrella, tie, bird, cat, dog, horse, sheep, cow, elephant, bear, zebra,
                    giraffe]
  min_score: 0.6               # detections below it are not masked (the thesis's minimum confidence)
  dilation_px: 0               # grow masks to cover soft borders a detector misses
  statistics_stride: 1         # use every n-th frame for the per-channel mean and std
  workers: 1                   # processes for the per-frame statistics (on Dask: the cluster's workers)
  chunksize: 16                # frames per task
