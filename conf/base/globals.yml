# Paths shared by the catalog and the parameters.
# data_root: where every layer lives; raw_root: the dataset ingestion reads (the raw layout
# in the README). Point raw_root at your own data in conf/local/globals.yml.
data_root: data
raw_root: ${data_root}/01_raw/synthetic_drive
