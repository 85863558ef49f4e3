# Quality: the learned ALIKED + LightGlue counts beside the thesis's ORB counts in both matching
# tables (patches and frames); see conf/base/parameters_evaluation.yml for the columns and cost.
evaluation:
  features: [orb, aliked_lightglue]
