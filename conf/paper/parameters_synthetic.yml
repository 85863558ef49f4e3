# Paper profile: the thesis's camera and route — 2,448 x 2,048 grayscale BMP frames along a
# 4.9-mile (7.9 km) route. Four traversals at about 1 m spacing are ~31,600 frames, about
# 159 GB of BMP: check the disk before running it. The second night drive is the known-map
# protocol's test drive (conf/base/parameters_protocols.yml).
synthetic:
  workers: 8
  image:
    width: 2448
    height: 2048
    hfov_deg: 60.0
    format: bmp
  world:
    route_length_m: 7886.0
    texture_px_per_m: 120.0
    sign_spacing_m: [14.0, 26.0]
