ingestion:
  format: cambridge
  cambridge_root: data/01_raw/KingsCollege
