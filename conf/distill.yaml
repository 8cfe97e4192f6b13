# scripts/distill.py: compress a trained cost function (the sum of all iterations' regressors) into one network.
#   python scripts/distill.py checkpoint=RUN/checkpoints/best.pt out=RUN/checkpoints/distilled.pt
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???     # the checkpoint to compress (RUN/checkpoints/best.pt)
out: ???            # where the distilled checkpoint goes (a .pt file; not overwritten unless overwrite=true)
overwrite: false          # replace an existing out= file
split: val          # held-out split the accuracy cost is measured on
device: cpu               # where the student is fitted: cpu, cuda or cuda:N
threads: null       # torch threads (null: torch's default)
seed: 0                   # seeds the student's initialisation and the sampled elements
hidden: 64          # hidden units of the student
members: 1          # student ensemble members (their mean)
activation: tanh          # the student's hidden activation: tanh | sigmoid | relu
steps: 1500         # full-batch Adam steps
lr: 0.01                  # Adam learning rate
samples: 20000      # training elements the student is fitted on

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
