# RobotCar Seasons v2 as its authors publish it (hloc's datasets/robotcar): images/<condition>/<camera>/,
# 3D-models/all-merged/all.nvm (the NVM reference model), intrinsics/{left,rear,right}_intrinsics.txt,
# queries/<condition>_queries_with_intrinsics.txt (hloc's pipelines/RobotCar writes them).
# Put it under data/01_raw/RobotCar-Seasons, or point raw_root at it in conf/local/globals.yml.
data_root: data/robotcar_seasons
raw_root: data/01_raw/RobotCar-Seasons
