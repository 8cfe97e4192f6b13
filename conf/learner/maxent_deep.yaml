# Maximum-entropy deep IRL (Wulfmeier et al. 2016): one convolutional network (the architecture of regressor=cnn,
# one member) maps the bands to log-costs; gradient = demonstrated minus the soft planner's expected visitation
# (Eq. 9.3), back-propagated, Adam (learch_torch/core/learners/parametric.py, docs/deep.md). Needs regressor=cnn.
_target_: learch_torch.core.learners.parametric.MaxEntDeep
temperature: 0.25         # T of the MaxEnt path distribution P(xi) ~ exp(-cost(xi) / T)
min_cost: null            # costs are min_cost + exp(s); null: 1.25 x 1.78 T, which keeps the soft planner finite
solver: linear            # the soft planner's solver: linear | log
lr: 0.01                  # Adam learning rate
steps: 10                 # Adam steps per iteration, each on soft plans of the current network
weight_decay: 0.0         # Adam's L2 on the weights
loss_floor: 0.05          # positive minimum of the loss-augmented costs (the val/objective the trainer reports)
objective_kind: mmp       # the objective the trainer evaluates: mmp (Eq. 6.1) | nll (Eq. 9.3)
normalize: path_length    # none | path_length (each demonstration's loss / its length) | example
l2: 0.0                   # unused (weight_decay regularises the network)
