# Exponentiated functional-gradient LEARCH (thesis Algorithm 11): log-cost += alpha_t h_t, cost = exp.
_target_: learch_torch.core.learners.ExponentiatedLearch
step_size:
  _target_: learch_torch.core.step_sizes.StepSize
  schedule: sqrt     # constant | sqrt (alpha0/sqrt(t)) | linear (alpha0/t)
  alpha0: ${oc.select:task.learner_defaults.alpha0,1.0}  # 1.0 unless the task sets its own (task=arm)
loss_floor: 0.05          # positive minimum of the loss-augmented costs
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length   # none | path_length | example
l2: 0.0                   # lambda of the functional regulariser
# Caution on terrain unlike any demonstrated element (learch_torch/core/learners/novelty.py): score +=
# novelty * min(cap, max(0, d(x)/d_q - 1)), d the distance to k-means centres of the demonstrated features, d_q its
# novelty_quantile over those rows. Applied where the model is validated and used, not in the training plans unless
# novelty_in_training. 1.0 / 0.9 chosen by a post-hoc scan on data seeds 3-4 (disjoint from the reported seeds).
novelty: ${oc.select:task.learner_defaults.novelty,1.0}  # 1.0 unless the task sets its own (task=arm: 0)
novelty_clusters: 32      # k-means centres of the demonstrated features
novelty_quantile: 0.9     # distances up to this quantile of the demonstrated rows' own count as familiar
novelty_cap: 4.0          # largest novelty (the largest score offset is novelty * novelty_cap)
novelty_in_training: false  # whether the training plans see the prior (false: only validation and use do)
