# Grasp prediction with a Barrett BH8-280 (learch_torch/tasks/grasp, thesis 6.5.2, docs/grasp.md). data.root: a
# folder with train/ val/ [test/] of NAME.obj|stl|ply (metres) + NAME.json {"grasps": [{"approach": [x, y, z],
# "roll": r, "spread": s, "standoff": d}, ...]}; null generates the default benchmark (objects of ten kinds with a
# hidden force-closure expert's grasps).
_target_: learch_torch.tasks.grasp.GraspTask
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: generate the benchmark (data.generated)
  generated:
    num_train: 12         # generated training objects
    num_val: 3            # generated validation objects
    num_test: 6           # generated test objects
    approaches_per_object: 2  # approach directions (examples) per object
    seed: 0               # seed of the generated objects and approaches
preshapes:                # 24 rolls x 13 spreads x 8 standoffs = 2,496 cells (thesis)
  rolls: 24               # hand rolls about the approach axis
  spreads: 13             # finger spread angles in [0, max_spread]
  standoffs: 8            # palm standoffs in [min_standoff, max_standoff]
  max_spread: 3.141592653589793  # rad, the widest finger spread
  min_standoff: 0.0       # m, nearest palm standoff
  max_standoff: 0.07      # m, farthest palm standoff
closing_steps: 97         # proximal angles of the closing table over [0, 2.44] rad
contact_tolerance: 0.004  # m
voxel: 0.004              # m, signed distance grid
margin: 0.04              # m of free space around each object in its grid
rays:
  tip_rings: 2            # cones of rays about each fingertip's pad normal (25, 50 deg)
  tip_ring_size: 6        # rays per fingertip cone
  palm_grid: 3            # 3 x 3 parallel rays over the palm face
  palm_cone: 6            # rays at 30 deg about the palm normal
ray_scale: 0.02           # feature exp(-hit distance / ray_scale)
max_range: 0.15
pca_dim: 15               # thesis: 15 principal directions of the training set
contact_features: true    # append 20 contact features (touching groups, closing angles, normal cosines, contact distances)
pca: null                 # {"mean", "components"} of a fitted PCA; null: fitted on the training split
loss_scale: 2.0           # Eq. 6.3 loss (m) times this = margin in cost units (costs start at 1)
friction: 0.5
expert:
  kind: ferrari_canny     # ferrari_canny (epsilon of the wrench hull; the keys below) | teleoperator (a smooth
                          # contact criterion: replace the whole entry, task.expert='{kind: teleoperator}')
  palm_weight: 0.05       # weight of palm contact in the expert's score
  centre_weight: 0.05     # weight of centring in the expert's score
  candidates: 400         # cells (most contacts first) whose wrench-hull epsilon the expert evaluates
learner_defaults:         # learner options this task sets (conf/learner/*.yaml read them; learner.X=... wins)
  novelty: 0.0            # no novelty prior: one demonstrated cell per example is too few rows for its centres
trainer_defaults:         # trainer options this task sets (conf/trainer/default.yaml reads them; trainer.X=... wins)
  monitor: val/fingertip_loss_cm  # best.pt by the headline metric (docs/grasp.md)
device: ${device}
cache_dir: null           # a folder for simulations and expert choices on disk (reruns skip them); null: memory only
