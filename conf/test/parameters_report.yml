report:
  profile: test
