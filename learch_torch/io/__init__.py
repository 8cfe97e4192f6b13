"""Input and output: checkpoints, run directories, data notes, TensorBoard logging (task formats: in tasks/)."""
