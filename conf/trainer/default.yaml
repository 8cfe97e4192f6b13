_target_: learch_torch.core.trainer.Trainer
iterations: 30
patience: null            # early stopping after this many validations without improvement
monitor: val/objective    # lower is better; also picks checkpoints/best.pt
eval_every: 1
threads: null             # planner threads; null = all CPUs
seed: ${seed}
resume: false
checkpoint_dir: ${hydra:runtime.output_dir}/checkpoints
train_metrics: true
progress: true
