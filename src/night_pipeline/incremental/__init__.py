"""Fingerprints for incremental runs: files, folders, values and code (no Kedro here).

The runner in ``night_pipeline.runners.incremental`` decides from these fingerprints which
nodes of a pipeline must run; this package only knows how to fingerprint things and how to
keep the manifest of what was made from what.
"""

from night_pipeline.incremental.codehash import function_fingerprint
from night_pipeline.incremental.fingerprint import FileStatCache, path_fingerprint, value_fingerprint
from night_pipeline.incremental.manifest import Manifest

__all__ = ["FileStatCache", "Manifest", "function_fingerprint", "path_fingerprint", "value_fingerprint"]
