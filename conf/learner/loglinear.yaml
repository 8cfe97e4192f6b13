# Log-linear LEARCH (thesis 6.4, Theorem 6.4.1): cost = exp(w . [x, 1]), whitened step w <- w - eta C^-1 g.
# No regressor is fitted (the direction is the closed-form linear least-squares fit; the one configured is unused).
_target_: learch_torch.core.learners.loglinear.LogLinearLearch
step_size:
  _target_: learch_torch.core.step_sizes.StepSize
  # constant | sqrt (alpha0/sqrt(t)) | linear (alpha0/t). sqrt 0.5 chosen on the validation maps of data seeds 5-6
  # (docs/learners.md, "Rare terrain"): the former constant 0.5 cycles between two iterates with period 2, and the lowest
  # validation objective then picks the worse of the two.
  schedule: sqrt
  alpha0: 0.5
ridge: 0.001            # C + ridge * trace(C)/D * I
l2: 0.0
loss_floor: 0.05
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length  # path_length | none
