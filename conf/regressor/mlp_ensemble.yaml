# k small MLPs fitted together to the impulses by weighted least squares (thesis 6.5 footnote 3).
_target_: learch_torch.core.regressors.MLPEnsembleRegressor
members: 8
hidden: 15
activation: sigmoid
steps: 150
lr: 0.03
max_samples: 4096
weight_decay: 0.0
device: ${device}
