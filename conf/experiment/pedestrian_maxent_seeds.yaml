# @package _global_
# doc: docs/pedestrian.md
# "Nonlinear MaxEnt (MLP ensemble) over seeds 0-3": the learch-train run behind repro_pedestrian_maxent.py, one
# per data set (give its folder as task.data.root=DIR): no novelty prior, 15 iterations, no train metrics,
# one torch thread.
# command: learch-train task=pedestrian task.data.root=DIR learner.objective_kind=nll learner.novelty=0 trainer.iterations=15 trainer.train_metrics=false trainer.torch_threads=1
# usage: learch-train experiment=pedestrian_maxent_seeds task.data.root=DIR
defaults:
  - override /task: pedestrian

learner:
  objective_kind: nll
  novelty: 0
trainer:
  iterations: 15
  train_metrics: false
  torch_threads: 1
