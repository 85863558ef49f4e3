report:
  profile: paper
