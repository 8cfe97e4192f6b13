# k small fully-convolutional nets fitted together to impulse patches by weighted least squares (deep functional
# gradients: exponentiated LEARCH whose regressor sees the image; learch_torch/core/conv.py, docs/deep.md).
_target_: learch_torch.core.conv.CNNRegressor
members: 4            # ensemble size k
width: 8              # hidden channels of each member
depth: 3              # conv layers (kernels receptive_field - 2 (depth - 2), then 3x3s, then 1x1)
receptive_field: 7    # cells a side one cost sees (odd)
activation: tanh      # tanh | relu | sigmoid
steps: 100            # full-batch Adam steps per fit
lr: 0.01              # Adam learning rate
max_samples: 2048     # weighted bootstrap sample per member
weight_decay: 0.0     # L2 on the weights
tile: 256             # output cells a side of one tile when whole maps are evaluated (memory, not values)
