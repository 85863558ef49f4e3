patches:
  patch_size: 32
  min_object_area_px: 4
  min_alignment_score: 0.2
  margin_px: 4
  search_px: 8
  min_lamp_views: 2
  workers: 1
