# conf/base's drive at its demo size under the harsher night, the queries on conf/base's lines
# (issue 31): conf/base_hard's other factor alone, in its own data folder.
# `kedro run --env base_harsh_night`.
data_root: data/base_harsh_night
raw_root: ${data_root}/01_raw/synthetic_drive
