# RobotCar Seasons v2 as its authors publish it (hloc's datasets/robotcar): images/<condition>/<camera>/,
# 3D-models/all-merged/all.nvm (the NVM reference model), intrinsics/{left,rear,right}_intrinsics.txt,
# queries/<condition>_queries_with_intrinsics.txt (hloc's pipelines/RobotCar writes them).
# Put it under data/01_raw/RobotCar-Seasons, or set raw_root below to where it is (--env
# robotcar_seasons reads conf/base and this folder only, not conf/local).
data_root: data/robotcar_seasons
raw_root: data/01_raw/RobotCar-Seasons
