# @package _global_
# doc: docs/taxi.md
# The taxi IOHC model with the full features (a unique cost per segment), fitted by the task for 50 iterations.
# command: learch-train task=taxi task.model=iohc task.features=full trainer.iterations=50 hydra.run.dir=RUN2
# usage: learch-train experiment=taxi_iohc hydra.run.dir=RUN2
defaults:
  - override /task: taxi

task:
  model: iohc
  features: full
trainer:
  iterations: 50
