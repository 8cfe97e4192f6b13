_target_: learch_torch.core.trainer.Trainer
iterations: 30
patience: null            # early stopping after this many validations without improvement
monitor: ${oc.select:task.trainer_defaults.monitor,val/objective}  # picks checkpoints/best.pt (a task may set its own: task=arm, grasp)
mode: ${oc.select:task.trainer_defaults.mode,min}  # min: lower monitor is better | max (e.g. val/turn_accuracy)
eval_every: 1
threads: null             # CPU thread budget of the run (planner threads); null = the CPUs this process may use
torch_threads: auto       # torch intra-op threads while training, within the budget. auto: before each iteration,
                          # the budget's cores other processes left free (all when idle, fewer when shared);
                          # an integer fixes it (bitwise-repeatable runs whatever the load); null = torch's default
deterministic: false      # true: reruns equal bit for bit whatever the load (governor off, torch_threads auto -> 1,
                          # torch.use_deterministic_algorithms); auto trades the last digits for speed (docs/learners.md)
seed: ${seed}
resume: false
checkpoint_dir: ${hydra:runtime.output_dir}/checkpoints
save_every: 1             # write checkpoints/last.pt every this many iterations (and after the last)
train_metrics: true
progress: true
backend: local            # local | ray (examples sharded over Ray workers; pip install -e '.[ray]', docs/scale.md)
ray:
  address: null           # null: a local cluster (or the running Ray); auto: the cluster of `ray start`
  workers: 2              # Ray workers the examples are sharded over
  threads_per_worker: 1   # CPU threads (planner and torch) of each worker
  gpus_per_worker: 0       # GPUs each worker reserves (0.5: two workers share one) when task.device is cuda
feature_cache: null       # out-of-core: a folder (or auto: RUN_DIR/feature_cache) for memory-mapped features (docs/scale.md)
