# learch-train / scripts/train.py: train a cost function from demonstrations.
#   python scripts/train.py task=navigation task.data.root=DIR trainer.iterations=N hydra.run.dir=RUN
#   learch-train experiment=NAME hydra.run.dir=RUN   # a run the docs report, conf/experiment/NAME.yaml
defaults:
  - task: navigation
  - learner: exp_learch
  - regressor: mlp_ensemble
  - trainer: default
  - logger: tensorboard
  - _self_
  - experiment: null   # a named run (conf/experiment/NAME.yaml, # @package _global_); the command line still wins
  - override hydra/job_logging: disabled   # no empty RUN/*.log: the tools print to the terminal
  - override hydra/hydra_logging: disabled

seed: 0               # seeds the regressor fits (the generated data has task.data.generated.seed)
device: cpu           # where features, regressors and cost evaluation live: cpu, cuda or cuda:N

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
