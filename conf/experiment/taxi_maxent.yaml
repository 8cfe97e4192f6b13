# @package _global_
# doc: docs/taxi.md
# MaxEnt per-segment taxi turn prediction through LEARCH (soft graph planner, NLL objective), generated network.
# command: learch-train task=taxi learner.objective_kind=nll hydra.run.dir=RUN
# usage: learch-train experiment=taxi_maxent hydra.run.dir=RUN
defaults:
  - override /task: taxi

learner:
  objective_kind: nll
