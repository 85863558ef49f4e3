"""Camera pose regression (the masking study) and its evaluation: regressor, loss, data, training,
errors, baselines, bootstrap intervals, saliency, figures. Plain Python on torch/numpy; no Kedro."""
