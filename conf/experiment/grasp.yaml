# @package _global_
# doc: docs/grasp.md
# The grasp example run on generated objects (thesis 6.5.2 / Fig. 6.6): 30 iterations of exponentiated LEARCH
# with a 3-unit MLP ensemble and step alpha0 0.3.
# command: python scripts/train.py task=grasp regressor.hidden=3 learner.step_size.alpha0=0.3 trainer.iterations=30 hydra.run.dir=RUN
# usage: python scripts/train.py experiment=grasp hydra.run.dir=RUN
defaults:
  - override /task: grasp

regressor:
  hidden: 3
learner:
  step_size:
    alpha0: 0.3
trainer:
  iterations: 30
