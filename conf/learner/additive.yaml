# Additive functional-gradient LEARCH (gradient boosting, thesis 6.3): cost += alpha_t h_t, truncated at min_cost.
_target_: learch_torch.core.learners.AdditiveLearch
step_size:
  _target_: learch_torch.core.step_sizes.StepSize
  schedule: sqrt          # constant | sqrt (alpha0/sqrt(t)) | linear (alpha0/t)
  alpha0: 0.5             # the initial step
loss_floor: 0.05          # positive minimum of the loss-augmented costs
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length    # none | path_length | example
l2: 0.0                   # lambda of the functional regulariser
min_cost: 0.01            # costs are truncated below at this value
