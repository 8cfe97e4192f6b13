# Quadruped footstep prediction (learch_torch/tasks/footstep, thesis 6.5.1). data.root: a folder with train/ val/
# [test/] of NAME.npy (H, W) float32 heights in metres + NAME.json {"cell_size", "sequences": [[{"stance",
# "heading", "foot", "chosen"}, ...], ...]}; null generates the default benchmark (docs/footstep.md).
_target_: learch_torch.tasks.footstep.FootstepTask
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: generate the benchmark (data.generated)
  generated:
    num_train: 8          # generated training boards
    num_val: 2            # generated validation boards
    num_test: 4           # generated test boards
    sequences_per_board: 2  # expert walks per board (random lateral start and heading)
    length: 3.0           # board length (m)
    width: 1.5            # board width (m)
    max_heading: 0.12     # headings drawn uniformly in [-max_heading, max_heading] (rad)
    seed: 0               # seed of the generated boards and walks
    max_steps: 0          # 0: walk each board to its far end
robot:
  stride: 0.12            # m per crawl cycle per foot
  grid: 31                # 31 x 31 = 961 candidates (thesis)
  spacing: 0.01           # m between candidates
sigmas: [0.01, 0.02, 0.04, 0.08]   # Gaussian smoothings of the heights (m)
fit_radii: [0.02, 0.05]            # the two local quadratic fits (m)
radius_scale: 0.03
loss: squared             # squared: 0.5 |v - v_i|^2 / sigma^2 (thesis) | bounded: 1 - exp(-...) in [0, 1]
loss_sigma: 0.02
loss_scale: 0.3         # chosen on validation seed 100 for exponentiated LEARCH with the squared loss (docs/footstep.md)
within: 0.02
rollout_steps: 20
cell_size: 0.01
device: ${device}
