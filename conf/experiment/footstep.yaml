# @package _global_
# doc: docs/footstep.md
# Footstep LEARCH on generated 3 m x 1.5 m boards at 1 cm (loss_scale 0.3): the task page's first run.
# command: python scripts/train.py task=footstep hydra.run.dir=RUN
# usage: python scripts/train.py experiment=footstep hydra.run.dir=RUN
defaults:
  - override /task: footstep
