# @package _global_
# doc: docs/grasp.md
# The grasp example run on the shipped objects (data/grasp_example), "Train, evaluate, predict": the settings
# of experiment=grasp on user data.
# command: python scripts/train.py task=grasp task.data.root=data/grasp_example trainer.iterations=30 regressor.hidden=3 learner.step_size.alpha0=0.3 hydra.run.dir=RUN
# usage: python scripts/train.py experiment=grasp_example hydra.run.dir=RUN
defaults:
  - override /task: grasp

task:
  data:
    root: data/grasp_example
regressor:
  hidden: 3
learner:
  step_size:
    alpha0: 0.3
trainer:
  iterations: 30
