mapping:
  traversal: db                  # the reference model's database images
