"""Input and output: checkpoints, datasets on disk, TensorBoard logging, pictures."""
