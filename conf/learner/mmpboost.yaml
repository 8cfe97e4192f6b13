# MmpBoost (thesis 6.6, Algorithm 12): per stage linear MMP on [x, 1, h_1(x), ...], then a regressor h_t fitted to
# the impulses on the base features becomes a new feature. The stage regressor is the configured one: add
# regressor=tree for the thesis's regression trees with 10 leaves (6.6.1), or keep the MLP ensemble.
_target_: learch_torch.core.learners.mmpboost.MmpBoost
inner_iterations: 10    # linear-MMP subgradient steps per stage
step_size:
  _target_: learch_torch.core.learners.linear_mmp.SubgradientStep
  schedule: sqrt          # constant | sqrt (alpha0/sqrt(t)) | linear (alpha0/t) | inverse_lambda (1/(l2 t))
  alpha0: 0.3             # the initial step
l2: 0.001
inner_average: true
positivity: augmented
loss_floor: 0.05
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length
min_cost: 0.001
projection_steps: 10000
