patches:
  raw_root: ${globals:raw_root}
  patch_classes: [traffic_sign]   # converted night -> day (the thesis)
  lamp_classes: [street_lamp]     # kept as locations only: their look varies too much to convert
  patch_size: 128                 # the thesis's crop; the U-Net takes multiples of 2^depth
  min_score: 0.6                  # detections below it are not used
  min_object_area_px: 30          # smaller objects are dropped and counted
  align_on: patch                 # patch: refine the alignment on the whole window | object: on the box + margin
  min_alignment_score: 0.15       # alignment score (normalised cross-correlation) to keep a pair; a window
                                  # scores lower than a box (more area, more night noise): see README
  margin_px: 8                    # context around the object's box (align_on: object)
  search_px: 24                   # largest parallax shift searched, in night pixels
  track_max_gap: 2                # frames an object may be missed and keep its identity
  min_lamp_views: 3               # detections needed to triangulate a lamp
  workers: 2                      # processes aligning night frames' objects (on Dask: the cluster's workers)
  chunksize: 4                    # night frames per task
