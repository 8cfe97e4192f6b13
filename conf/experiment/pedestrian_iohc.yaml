# @package _global_
# doc: docs/pedestrian.md
# Linear IOHC pedestrian prediction (Algorithm 15, Eq. 9.2), fitted by the task itself for 60 iterations on the
# shipped tracks: nll_per_step 1.2875 on the test split (docs/pedestrian.md, "The same runs through learch-train").
# command: learch-train task=pedestrian task.model=iohc trainer.iterations=60 hydra.run.dir=RUN2
# usage: learch-train experiment=pedestrian_iohc hydra.run.dir=RUN2
defaults:
  - override /task: pedestrian

task:
  model: iohc
trainer:
  iterations: 60
