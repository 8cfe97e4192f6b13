# Behavioural cloning (thesis 5.6): a next-move classifier (8 neighbours) from the window of features or pixels
# around the current cell and the direction and distance to the goal, trained by Adam on the cross-entropy of the
# demonstrated moves; no cost function. Evaluation and prediction roll it out from start to goal (a loop or the
# step cap is a failure, counted: rollout_failures) (learch_torch/core/learners/bc.py, docs/deep.md).
_target_: learch_torch.core.learners.bc.BehaviouralCloning
window: 3                 # cells a side of the window the classifier sees (odd)
hidden: 32                # units of each hidden layer of the classifier
layers: 1                 # hidden layers (0: a linear classifier)
activation: relu          # relu | tanh | sigmoid
lr: 0.003                 # Adam learning rate
steps: 50                 # Adam steps per iteration, each on a minibatch of demonstrated moves
batch_size: 512           # demonstrated moves per Adam step
weight_decay: 0.01        # Adam's L2 on the weights
step_cap: 4.0             # a rollout fails after step_cap x (H + W) moves without reaching the goal
revisits: fail            # fail: entering a visited cell is a loop | avoid: the best move to an unvisited cell (none: a dead end)
