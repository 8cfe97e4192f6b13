# LADAR point-cloud classification (learch_torch/tasks/ladar, thesis 7.4.2; docs/ladar.md): ground by a height
# threshold, the other points by an associative Markov network over their k nearest neighbours (alpha-expansion
# graph cuts, PyMaxflow: the ladar extra) fitted by the task (task.fit; trainer.iterations steps). The learner
# and regressor configs are unused.
_target_: learch_torch.tasks.ladar.LadarTask
data:
  root: null              # a folder of train/ val/ test/ point clouds (.npz points+labels, .npy (n, 4), .ply x y z label); null: generate
  generated:
    seed: ${seed}         # seed of the scenes and of the scans
    size: 60.0            # the scene is a square of this side (metres)
    buildings: 4          # buildings (boxes) per scene
    trees: 10             # trees (a trunk and three spherical crowns) per scene
    shrubs: 14            # shrubs (flattened spheres) per scene
    points: 100000        # laser rays cast per scene (misses and out-of-range returns are dropped)
    poses: 20             # scanner poses along the vehicle path y = 0
    range_noise: 0.02     # standard deviation of the range noise (metres)
    max_range: 40.0       # the scanner's range (metres)
train_scenes: 2           # generated training scenes
val_scenes: 1             # generated validation scenes
test_scenes: 2            # generated test scenes
neighbours: 4             # k of the k-nearest-neighbour AMN edges
ground_threshold: 0.25    # points at most this high above the estimated ground are labelled ground (metres)
fit:                      # how the AMN is fitted
  method: subgradient     # subgradient (projected, 7.1) | newton (the approximate Newton step of 7.4.2, footnote 9)
  schedule: sqrt          # step size rule: sqrt alpha0/sqrt(t) | constant | linear alpha0/t | inverse_lambda 1/(lambda t)
  alpha0: 0.5             # alpha0 of the rule (0.5 with sqrt: the thesis's 1/(2 sqrt(t)))
  l2: null                # lambda of Eq. 7.4; null: 1/(200 N), N training scenes
  eps: 0.1                # epsilon of the Newton step's (H_t + eps I)^-1
device: ${device}         # unused: graph cuts run on the CPU
trainer_defaults:         # trainer options this task sets (conf/trainer/default.yaml reads them; trainer.X=... wins)
  monitor: val/accuracy   # best.pt: the highest validation per-point accuracy
  mode: max               # higher is better
