"""Custom Kedro datasets, in the kedro-datasets style."""
