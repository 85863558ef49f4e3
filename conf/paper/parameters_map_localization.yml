# Every test frame; the map itself keeps conf/base's values (hloc's SIFT settings).
map_localization:
  run:
    queries:
      stride: 1
  evaluation:
    n_boot: 2000
