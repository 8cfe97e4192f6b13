# learch-predict / scripts/predict.py: answer queries with a trained cost function, from its checkpoint alone.
#   python scripts/predict.py checkpoint=CK image=IMG.png start=[r,c] goal=[r,c] out_dir=DIR
#   python scripts/predict.py checkpoint=CK queries=Q.json out_dir=DIR
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???       # a .pt file written by learch-train or learch-distill (e.g. RUN/checkpoints/best.pt)
queries: null         # a JSON list of query objects (the task's query keys); relative files resolve beside it
out_dir: predictions  # folder for prediction(s).json and the pictures (created if missing)
overwrite: false      # replace answers and pictures an earlier prediction left in out_dir
device: cpu           # where the cost function runs: cpu, cuda or cuda:N (features and planning stay on the CPU)
# Single-query keys (KEY=VALUE) are those of the checkpoint's task (its query_keys: navigation image, start,
# goal); learch-predict reads them from the checkpoint, so they are not listed here (--help checkpoint=CK).

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
