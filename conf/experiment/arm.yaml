# @package _global_
# doc: docs/arm.md
# LEARCH through CHOMP on generated household scenes (3/2/3 scenes of 5 problems, 30 iterations): 2.22 cm
# body-path distance on the 13 test problems (docs/results/arm.md, "LEARCH through CHOMP").
# command: python scripts/train.py task=arm hydra.run.dir=RUN
# usage: python scripts/train.py experiment=arm hydra.run.dir=RUN
defaults:
  - override /task: arm
