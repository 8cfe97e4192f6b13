# @package _global_
# doc: docs/arm.md
# The arm run with Hamiltonian Monte Carlo CHOMP as the task's planner.
# command: python scripts/train.py task=arm task.chomp.method=hmc hydra.run.dir=RUN_HMC
# usage: python scripts/train.py experiment=arm_hmc hydra.run.dir=RUN_HMC
defaults:
  - override /task: arm

task:
  chomp:
    method: hmc
