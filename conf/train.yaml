# learch-train / scripts/train.py: train a cost function from demonstrations.
#   python scripts/train.py task=navigation task.data.root=DIR trainer.iterations=N hydra.run.dir=RUN
defaults:
  - task: navigation
  - learner: exp_learch
  - regressor: mlp_ensemble
  - trainer: default
  - logger: tensorboard
  - _self_

seed: 0
device: cpu

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
