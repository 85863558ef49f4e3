report:
  profile: quality
