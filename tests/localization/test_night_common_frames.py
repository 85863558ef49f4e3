from night_pipeline.localization.night import common_frame_ids


def test_the_rows_frames_are_the_intersection_of_the_methods_present():
    tested = {1, 2, 3, 4}
    # A converted {1, 2, 3}, B {1, 2}; C converted only another traversal's frames: no row, no say
    common, present = common_frame_ids(tested, {"A": {1, 2, 3}, "B": {1, 2}, "C": {9}})
    assert (common, present) == ({1, 2}, ["A", "B"])
    assert common_frame_ids(tested, {}) == (tested, [])  # no method: every tested frame
    assert common_frame_ids(tested, {"A": {1}, "B": {2}}) == (set(), ["A", "B"])
