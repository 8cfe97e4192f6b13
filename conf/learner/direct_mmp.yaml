# The convolutional network of regressor=cnn (one member) trained end to end by the MMP subgradient (Eq. 6.1):
# demonstrated minus loss-augmented A* visitation, back-propagated, Adam; parametric, no ensemble
# (learch_torch/core/learners/parametric.py, docs/deep.md). Needs regressor=cnn.
_target_: learch_torch.core.learners.parametric.DirectMMP
lr: 0.01                  # Adam learning rate
steps: 10                 # Adam steps per iteration, each on loss-augmented plans of the current network
weight_decay: 0.0         # Adam's L2 on the weights
min_cost: 0.0             # costs are min_cost + exp(s) (0: exp(s))
loss_floor: 0.05          # positive minimum of the loss-augmented costs
objective_kind: mmp       # mmp (Eq. 6.1, loss-augmented) | nll (Eq. 9.3)
normalize: path_length    # none | path_length | example
l2: 0.0                   # unused (weight_decay regularises the network)
