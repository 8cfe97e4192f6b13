# Exponentiated functional-gradient LEARCH (thesis Algorithm 11): log-cost += alpha_t h_t, cost = exp.
_target_: learch_torch.core.learners.ExponentiatedLearch
step_size:
  _target_: learch_torch.core.step_sizes.StepSize
  schedule: sqrt     # constant | sqrt (alpha0/sqrt(t)) | linear (alpha0/t)
  alpha0: 1.0
loss_floor: 0.05
normalize: path_length   # none | path_length | example
l2: 0.0
