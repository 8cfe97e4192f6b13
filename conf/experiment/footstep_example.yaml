# @package _global_
# doc: docs/footstep.md
# Footstep LEARCH on the shipped example boards (data/footstep_example), "Commands".
# command: python scripts/train.py task=footstep task.data.root=data/footstep_example hydra.run.dir=RUN
# usage: python scripts/train.py experiment=footstep_example hydra.run.dir=RUN
defaults:
  - override /task: footstep

task:
  data:
    root: data/footstep_example
