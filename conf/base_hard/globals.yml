# conf/base's drive at its demo size, made hard where the field is hard (issue 31): its own data
# folder, so it never replaces the default drive's outputs. `kedro run --env base_hard`.
data_root: data/base_hard
raw_root: ${data_root}/01_raw/synthetic_drive
