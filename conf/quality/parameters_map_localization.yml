# Quality: both night traversals of the 600 m drive, every 4th test frame of each (~9 inputs per
# night frame keep the stage near 10 minutes on 2 cores).
map_localization:
  run:
    queries:
      stride: 4
    localize:
      k: 20                        # hloc's retrieval depth (Aachen / RobotCar: 20-50)
  evaluation:
    n_boot: 2000
