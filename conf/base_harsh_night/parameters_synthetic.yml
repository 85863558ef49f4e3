synthetic:
  # conf/quality's `harsh_night` set (chosen there before any table of it was seen) on conf/base's
  # three traversals: half the ambient light and the lamps' power, 0.7 of the exposure, twice the
  # noise, a 4 px motion smear and veiling glare; the traversals are conf/base's (the day control and
  # the night within 0.3 m of the map's line, on its heading). Beside conf/base_viewpoint (the lane
  # offset alone) it says which of conf/base_hard's two factors makes the night fail there.
  named_set: harsh_night
  named_sets:
    harsh_night:
      lighting:
        night_ambient: 0.0125
        lamp_power: 15.0
        night_exposure: 0.7
        read_noise: 0.024
        shot_noise: 0.03
        night_motion_blur_px: 4.0
        glare_gain: 0.35
        glare_sigma_px: 60.0
