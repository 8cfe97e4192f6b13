# @package _global_
# doc: docs/pedestrian.md
# Nonlinear MaxEnt pedestrian prediction through LEARCH (soft planner, NLL objective) on the shipped
# data/pedestrian_example tracks.
# command: learch-train task=pedestrian learner.objective_kind=nll hydra.run.dir=RUN
# usage: learch-train experiment=pedestrian_maxent hydra.run.dir=RUN
defaults:
  - override /task: pedestrian

learner:
  objective_kind: nll
