# The test profile keeps its outputs apart from the demo's.
data_root: data/test
raw_root: data/test/01_raw/synthetic_drive
