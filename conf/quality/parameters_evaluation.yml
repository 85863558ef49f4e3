# Quality: learned ALIKED counts beside the thesis's ORB counts in both matching tables (patches and
# frames); see conf/base/parameters_evaluation.yml for the columns. aliked_nn_fast (mutual nearest
# neighbours), not aliked_lightglue: LightGlue's counts would add ~9,100 CPU-s (~76 min on 2 cores,
# benchmarks/evaluation_feature_cost.py) to an evaluation of ~930 CPU-s; conf/paper has them.
# aliked_nn_fast adds 1.0 CPU-s a test patch (256 keypoints) and 2.6 a frame (512): ~2,400 CPU-s.
evaluation:
  features: [orb, aliked_nn_fast]
