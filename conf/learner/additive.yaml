# Additive functional-gradient LEARCH (gradient boosting, thesis 6.3): cost += alpha_t h_t, truncated at min_cost.
_target_: learch_torch.core.learners.AdditiveLearch
step_size:
  _target_: learch_torch.core.step_sizes.StepSize
  schedule: sqrt
  alpha0: 0.5
loss_floor: 0.05
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length
l2: 0.0
min_cost: 0.01
