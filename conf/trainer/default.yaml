_target_: learch_torch.core.trainer.Trainer
iterations: 30
patience: null            # early stopping after this many validations without improvement
monitor: val/objective    # lower is better; also picks checkpoints/best.pt
eval_every: 1
threads: null             # CPU thread budget of the run (planner threads); null = the CPUs this process may use
torch_threads: 1          # torch intra-op threads while training, within the budget; null = torch's default.
                          # 1 keeps iterations fast when other jobs share the cores (torch's OpenMP workers spin)
seed: ${seed}
resume: false
checkpoint_dir: ${hydra:runtime.output_dir}/checkpoints
train_metrics: true
progress: true
backend: local            # local | ray (examples sharded over Ray workers; pip install 'learch-torch[ray]', docs/scale.md)
ray:
  address: null           # null: a local cluster (or the running Ray); auto: the cluster of `ray start`
  workers: 2
  threads_per_worker: 1
feature_cache: null       # out-of-core: a folder (or auto: RUN_DIR/feature_cache) for memory-mapped features (docs/scale.md)
