# learch-evaluate / scripts/evaluate.py: metrics of a checkpoint on a data split, as one JSON object.
#   python scripts/evaluate.py checkpoint=CK task.data.root=DIR split=test
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???     # a .pt file written by learch-train or learch-distill
split: test         # train, val or test
device: cpu         # where the cost function runs: cpu, cuda or cuda:N
threads: null       # planner threads (null: all CPUs)
pictures: false     # true: a PNG per example (demonstrated vs learned plan), in RUN/pictures/SPLIT
# Overrides of the checkpoint's task config (null keeps the checkpoint's value).
task:
  data:
    root: null      # evaluate on this data folder instead of the checkpoint's

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
