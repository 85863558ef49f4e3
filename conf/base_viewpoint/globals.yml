# conf/base's drive at its demo size with the query drives a lane aside, the night as conf/base's
# (issue 31): one factor of conf/base_hard alone, in its own data folder. `kedro run --env base_viewpoint`.
data_root: data/base_viewpoint
raw_root: ${data_root}/01_raw/synthetic_drive
