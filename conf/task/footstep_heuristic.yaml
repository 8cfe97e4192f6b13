# A learned heuristic for the footstep planner (learch_torch/tasks/footstep_heuristic, thesis 6.6.2 and 8.1;
# docs/footstep_heuristic.md): regressed MMP, fitted by the task itself (the learner and regressor configs are
# unused): each of trainer.iterations is one MmpBoost stage on the optimal plans' body paths, then the scale of
# the 2-D cost-to-go regressed on the plans' true remaining costs. data.root: a folder of train/ val/ [test/] with
# NAME.npy (H, W) float32 heights in metres + NAME.json {"cell_size", "queries": [{"start": [x, y, heading],
# "goal": [x, y], "radius"}]} (or a footstep task's "sequences"); null generates boards (data.generated).
_target_: learch_torch.tasks.footstep_heuristic.FootstepHeuristicTask
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: generate boards (data.generated)
  generated:
    num_train: 16         # generated training boards (one query each, start left, goal right)
    num_val: 4            # generated validation boards
    num_test: 16          # generated test boards
    seed: 0               # data seed: board i of a split from default_rng([seed, 1|2|3, i]) (the benchmark's boards)
    terrain: default      # board family: default | rough | walls | walls-large | walls-xl
robot: biped              # biped | quadruped
lattice_cell: 0.05        # metres per footstep lattice cell
headings: 16              # headings of the footstep lattice (a multiple of 4)
grid_cell: null           # metres per cell of the 2-D planner's grid (null: the lattice's cell)
clearance: false          # add the distance-to-height-jump features (3, 6, 12 cm)
loss_scale: 1.0           # margin of the Hamming loss field around the body path (2-D cost units)
scale_quantile: null      # null: least-squares scale; q in (0, 1]: largest scale admissible on a fraction q of training states
fit:                      # regressed MMP's first stage: MmpBoost (Algorithm 12) with regression trees
  inner_iterations: 10    # linear-MMP subgradient steps per stage
  leaves: 10              # leaves per regression tree
  alpha0: 0.3             # subgradient step alpha0 / sqrt(t)
method: regressed_mmp     # regressed_mmp (two stages: MmpBoost on the paths, then a scale) | mmsr (thesis 8: costs fitted to the true cost-to-go) | mmsr_value (mmsr + value features)
mmsr:                     # maximum margin structured regression (method mmsr | mmsr_value; docs/footstep_heuristic.md)
  epsilon: 0.1            # insensitivity margin of Eq. 8.1 (footstep-cost units)
  alpha0: 0.2             # functional step alpha0 / sqrt(t) on the log-costs (exponentiated functional gradient)
  leaves: 10              # leaves per regression tree
  value_alpha0: 1.0       # subgradient step value_alpha0 / sqrt(t) of the value-feature weights (mmsr_value)
  value_l2: 0.001         # lambda of lambda/2 |u|^2 on the value-feature weights
trainer_defaults:         # trainer options this task sets (trainer.X=... wins)
  monitor: val/uninflated/expansion_ratio_mean  # best.pt: the largest mean expansion ratio over Euclidean, uninflated
  mode: max               # a larger expansion ratio is better
