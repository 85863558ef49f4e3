# The paper (a GPU): ALIKED and DISK matched by LightGlue beside the thesis's ORB counts.
evaluation:
  features: [orb, aliked_lightglue, disk_lightglue]
