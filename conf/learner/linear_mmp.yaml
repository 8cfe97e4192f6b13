# Linear MMP by the subgradient method (thesis 5.3, chapters 3 and 7): cost = w . [x, 1], Eq. 5.7-5.9, with the
# approximate projection onto cost positivity of Algorithm 10. No regressor is fitted (the one configured is unused).
_target_: learch_torch.core.learners.linear_mmp.LinearMMP
step_size:
  _target_: learch_torch.core.learners.linear_mmp.SubgradientStep
  schedule: sqrt        # constant | sqrt (r/sqrt(t), r = alpha0) | linear (alpha0/t) | inverse_lambda (1/(l2 t))
  alpha0: 0.3             # r, the initial step
l2: 0.001               # lambda of Eq. 5.7
mode: batch             # batch (one step on the full subgradient) | incremental (one step per example)
average: true           # validate, checkpoint and predict with the averaged iterate
positivity: augmented   # augmented (w.x >= floor + loss: Eq. 5.7 exactly) | cost (w.x >= min_cost) | none
loss_floor: 0.05
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length  # path_length (1/B_i of Eq. 7.4) | none
min_cost: 0.001         # truncation of the linear link on maps the constraints never saw
projection_steps: 10000
