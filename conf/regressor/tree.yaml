# A regression tree with 10 leaves fitted to the impulses by weighted least squares (scikit-learn; thesis 6.6.1).
_target_: learch_torch.core.regressors.TreeRegressor
max_leaf_nodes: 10
min_samples_leaf: 1
max_samples: null
