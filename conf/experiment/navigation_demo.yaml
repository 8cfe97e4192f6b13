# @package _global_
# doc: docs/results/navigation.md
# The default navigation benchmark of `make demo` ("The demo run and the novelty prior"): 30 iterations of
# exponentiated LEARCH (8 x 15 MLP ensemble) on the 32 generated 128x128 training maps, data seed 0. Every
# setting is the shipped default, so the experiment only names the run.
# command: python scripts/train.py hydra.run.dir=RUN
# usage: learch-train experiment=navigation_demo hydra.run.dir=RUN
defaults:
  - override /task: navigation
