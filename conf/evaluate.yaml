# learch-evaluate / scripts/evaluate.py: metrics of a checkpoint on a data split, as one JSON object.
#   python scripts/evaluate.py checkpoint=CK task.data.root=DIR split=test
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???
split: test
device: cpu
threads: null
# Overrides of the checkpoint's task config (null keeps the checkpoint's value).
task:
  data:
    root: null

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
