ingestion:
  workers: 1
