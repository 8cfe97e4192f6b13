# The L2 functional bundle method (thesis 4.3) on the MMP functional: cuts from each iteration's functional
# gradient, the dual QP on the simplex (Eq. 4.27-4.28) solved to gap_tol, and the hypothesis as a linear combination
# of the fitted approximators (variant: combination), or one approximator fitted to the bundle's optimal function
# values (variant: values, thesis 11.2).
_target_: learch_torch.core.learners.bundle.FunctionalBundle
l2: 0.5                 # lambda of the functional regulariser (per training element); values variant: ~50.
                        # 0.5 chosen on the validation maps of data seeds 5-6 from {0.5, 1, 2} (docs/learners.md; was 2)
variant: combination    # combination | values
gap_tol: 1.0e-09        # relative primal-dual gap of the dual QP
max_qp_iterations: 20000
ridge: 1.0e-10
loss_floor: 0.05
objective_kind: mmp     # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3, for soft planners: task=pedestrian, taxi)
normalize: path_length
min_cost: 0.01
background: 1.0         # values variant: cut-free points added to the fit, per point with a cut
prox: auto              # mu of the proximal term around the best iterate so far (0: the plain bundle of 4.3); auto:
                        # 2 for combination (chosen on the validation maps of data seeds 5-6 from {0, 0.5, 2, 8},
                        # docs/learners.md), 0 for values (no centre)
cuts: auto              # local (risk as evaluated, truncated cells left out) | convex (untruncated functional) | auto
