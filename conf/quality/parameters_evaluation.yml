# Quality: learned ALIKED counts beside the thesis's ORB counts in both matching tables (patches and
# frames); see conf/base/parameters_evaluation.yml for the columns. aliked_nn_fast (mutual nearest
# neighbours), not aliked_lightglue: LightGlue's counts would add ~9,100 CPU-s (~76 min on 2 cores,
# benchmarks/evaluation_feature_cost.py) to an evaluation of ~930 CPU-s; conf/paper has them.
evaluation:
  features: [orb, aliked_nn_fast]
