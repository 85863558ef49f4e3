# Paper profile: 2,448 x 2,048 BMP frames (about 5 MB each): decode on more processes.
ingestion:
  workers: 8
  chunksize: 4
