# Aachen Day-Night v1.1 as its authors publish it (hloc's datasets/aachen_v1.1): images/images_upright/
# (db/, query/), 3D-models/aachen_v_1_1/ (the COLMAP reference model), queries/*_with_intrinsics.txt.
# Put it under data/01_raw/aachen_v1.1, or point raw_root at it in conf/local/globals.yml.
data_root: data/aachen_v1_1
raw_root: data/01_raw/aachen_v1.1
