_target_: learch_torch.io.tensorboard.TensorBoardLogger
log_dir: ${hydra:runtime.output_dir}/tb
images_every: 5
num_images: 2
histograms: true
