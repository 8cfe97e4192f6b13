_target_: learch_torch.io.tensorboard.NullLogger
