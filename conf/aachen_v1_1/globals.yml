# Aachen Day-Night v1.1 as its authors publish it (hloc's datasets/aachen_v1.1): images/images_upright/
# (db/, query/), 3D-models/aachen_v_1_1/ (the COLMAP reference model), queries/*_with_intrinsics.txt.
# Put it under data/01_raw/aachen_v1.1, or set raw_root below to where it is (--env aachen_v1_1 reads
# conf/base and this folder only, not conf/local).
data_root: data/aachen_v1_1
raw_root: data/01_raw/aachen_v1.1
