# Evaluation protocols (night_pipeline.protocols): which night frames a converter fits on and which it
# is tested on. Patches, translation, evaluation and the localizations of converted frames run once per
# protocol, each in the Kedro namespace of its name (unseen_places.*, known_map.*); the tables in
# 08_reporting stack them with a `protocol` column. A protocol the drive cannot run (known_map with a
# single night traversal, as in conf/base) is left out with its reason.
protocols:
  unseen_places:      # test signs and places never seen in fitting: annotation.split's split by place
    name: unseen_places
    split: by_place
    instances: pipeline          # test patches around segmentation.source's instances
  known_map:          # fitted on one night drive of the route, tested on another (same places)
    name: known_map
    split: by_traversal
    train_traversals: [night_1]  # every night frame of these fits ...
    test_traversals: [night_2]   # ... and every night frame of these tests
    # The detector trains on labelled frames of every traversal at the training places, test
    # traversal included, so its instances on the test drive are not unseen: cut around the truth.
    instances: ground_truth
    test_patches_per_sign: 4     # evenly along each sign's track; intervals are resampled by sign
    translation: {}              # overrides of `translation` for this protocol (e.g. longer training)
# The second day target of every protocol: test patches are also scored against the day patches of
# this drive at the same signs — a day drive the map was not built from and no converter learned (the
# first target is pairing's reference traversal, which localization matches against). Null, or a
# traversal the drive lacks: left out.
control_day:
  traversal: day_2
