# Put the scene (e.g. KingsCollege with dataset_train.txt / dataset_test.txt) under
# data/01_raw/KingsCollege, or point cambridge_root at it in conf/local.
data_root: data/cambridge
raw_root: data/01_raw/KingsCollege
