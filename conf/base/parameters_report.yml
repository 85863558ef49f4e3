report:
  profile: base                  # named in every section's first line
  raw_root: ${globals:raw_root}
