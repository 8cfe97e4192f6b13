# Differentiation of the A* planner as a black box (Vlastelica et al. 2020): Hamming loss of the planned path
# against the demonstration, gradient (v(c') - v(c)) / lambda from a second plan on c' = c + lambda (1 - 2 y*),
# back-propagated into the network of regressor=cnn (one member), Adam (learch_torch/core/learners/parametric.py).
_target_: learch_torch.core.learners.parametric.Blackbox
interpolation: 1.0        # lambda of the perturbation, in cost units
lr: 0.01                  # Adam learning rate
steps: 10                 # Adam steps per iteration, each on two A* plans of the current network
weight_decay: 0.0         # Adam's L2 on the weights
min_cost: 0.0             # costs are min_cost + exp(s) (0: exp(s))
loss_floor: 0.05          # the smallest perturbed cost (and of the loss-augmented val/objective)
objective_kind: mmp       # the objective the trainer evaluates: mmp (Eq. 6.1) | nll (Eq. 9.3)
normalize: path_length    # none | path_length | example
l2: 0.0                   # unused (weight_decay regularises the network)
