# Pedestrian prediction (learch_torch/tasks/pedestrian, thesis 9.5.3; docs/pedestrian.md). Train the MaxEnt model
# with learch-train task=pedestrian learner.objective_kind=nll (learner=exp_learch: the nonlinear MLP-ensemble
# version; learner=loglinear: linear MaxEnt); the linear Gibbs / IOHC models with learch-train task=pedestrian
# task.model=gibbs|iohc (the task fits them by Algorithm 15 with task.fit; trainer.iterations iterations).
# data.root: a folder with train/ val/ [test/] of NAME.png (0 obstacle, 255 free) + NAME.json {"cell_size",
# "tracks": [{"goal": [r, c], "cells": [[r, c], ...]}]}; null: data.source.
# Tracks in metres over a ROS map (docs/your_data.md): task.data.format=tracks task.data.tracks=FILE
# task.data.map=MAP.yaml [task.data.fps=FPS task.data.goals=FILE].
_target_: learch_torch.tasks.pedestrian.PedestrianTask
model: maxent           # maxent (a LEARCH cost function: the learner) | gibbs | iohc (fitted by the task: task.fit)
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: data.source
  source: example       # example: data/pedestrian_example (shipped) | generated: simulate (needs jupedsim)
  format: folder        # folder: data.root or data.source | tracks: track files in metres over a ROS map
  tracks: null          # format=tracks: a `frame id x y` text file (metres) or a jupedsim SQLite file, or {train: F, val: F}
  map: null             # format=tracks: the ROS map_server YAML (image, resolution, origin, negate, thresholds)
  fps: null             # format=tracks: frames per second of a text track file (a jupedsim file holds its own)
  goals: null           # format=tracks: optional `id x y` goals file (else a track's goal is where it ends)
  generated:
    num_train: 20         # simulated training tracks (data.source=generated)
    num_val: 20           # simulated validation tracks
    num_test: 20          # simulated test tracks
    seed: 0               # seed of the simulated office and people
    width: 12.0           # office width (m)
    height: 9.0           # office height (m)
    cell_size: 0.15       # m per cell (thesis: 0.15)
    waypoints: [0, 1]     # (min, max) intermediate waypoints per person
temperature: 2.0        # MaxEnt T (energy = cost / T); with floor, chosen on the validation tracks of seeds 4-5
floor: 2.0              # MaxEnt cost floor in units of T: plans with c + floor*T; > 1.78 keeps soft values finite for any c >= 0
sigmas: [1.0, 2.0, 4.0, 8.0]
lags: [1, 2, 4, 8]
horizon: 20
cut_every: 10
samples: 100
coverage_mass: 0.9
futures: 10
seed: ${seed}
metric_rng: sequential   # coverage sampling: sequential (one stream over a split's tracks) | per_track (trainer.backend=ray needs it)
device: ${device}
learner_defaults:       # learner options this task sets (conf/learner/exp_learch.yaml reads them; learner.X=... wins)
  novelty: 0.0          # exp LEARCH's novelty prior off: it raised the validation NLL of seeds 4-5 (docs/pedestrian.md)
fit:                    # Algorithm 15 of task.model=gibbs|iohc (the learner and regressor are then unused)
  step: 2.0             # alpha_0 of the exponentiated-gradient step on the log-weights (chosen on seeds 4-5's val)
  schedule: sqrt        # sqrt: alpha_0 / sqrt(k + 1) | constant
  objective: nll        # nll (Eq. 9.3) | perceptron | expert_augmentation | soft_backup (convex approximations)
  l2: 0.0               # lambda/2 |w|^2
  strategy: joint       # joint | three_step (9.3: Gibbs, then the value weights, then both; task.model=iohc)
  temperature: 1.0      # T of w.F/T: the weights absorb it; Algorithm 15 starts at w_0 = 1/T
