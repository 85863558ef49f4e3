# Cambridge Landmarks profile: the scene is read by the ingestion adapter, not from the raw
# layout, so the raw-layout inputs are stand-ins and there is no synthetic truth.
raw_traversals:
  type: MemoryDataset
  data: cambridge
raw_metadata:
  type: MemoryDataset
  data: {}
raw_cameras:   # Cambridge frames carry no cameras.json: ingestion checks it for the raw layout only
  type: MemoryDataset
  data: {}
