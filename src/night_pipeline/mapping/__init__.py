"""Structure-based localization against a 3-D map of the day traversal, in hloc's steps.

One module per step, each usable on its own from a notebook or a script:

- :mod:`.features`: local features with named configurations (``CONFS``: ``sift``, ``sift_dark``,
  ``orb``), stored one file per frame;
- :mod:`.pairs`: the map's image pairs from the reference poses;
- :mod:`.matching`: mutual nearest neighbours with Lowe's ratio test, and the epipolar check with
  known poses;
- :mod:`.triangulation`: a COLMAP reconstruction with the known poses, its points triangulated by
  ``pycolmap.triangulate_points`` (as hloc's ``triangulation.py``);
- :mod:`.sfm_map`: the map on disk (COLMAP model, features, global descriptors) and its building;
- :mod:`.localize`: retrieval, 2-D–3-D matches and ``pycolmap.estimate_and_refine_absolute_pose``
  for one query (as hloc's ``localize_sfm.py``); a query without a pose is a failure with a reason;
- :mod:`.evaluate`: errors, shares within the benchmark thresholds, intervals resampled by place.

Nothing here imports Kedro.
"""
