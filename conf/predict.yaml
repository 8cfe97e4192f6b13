# learch-predict / scripts/predict.py: plan on new images from a checkpoint alone.
#   python scripts/predict.py checkpoint=CK image=IMG.png start=[r,c] goal=[r,c] out_dir=DIR
#   python scripts/predict.py checkpoint=CK queries=Q.json out_dir=DIR
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???
image: null
start: null
goal: null
queries: null
out_dir: predictions
device: cpu

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
