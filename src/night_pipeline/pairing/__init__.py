"""Pairing of night frames with day frames of the same place.

``candidates``: GPS fixes to metres, a KD-tree, radius and heading agreement; ``retrieval``: a
weight-free global descriptor for frames without GPS; ``features`` and ``verify``: ORB on
contrast-normalised images, ratio test and a RANSAC homography; ``pairing``: the whole
per-night-frame decision; ``metrics``: accuracy against the synthetic truth.
"""
