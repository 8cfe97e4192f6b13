# LEARCH through CHOMP (learch_torch/tasks/arm, thesis ch. 10 future work, docs/arm.md): a per-voxel workspace
# cost for the WAM learned from demonstrated trajectories; the planner is CHOMP with the learned cost field added
# to its objective. data.root: a folder with train/ val/ [test/], each scenes/NAME.yaml|json (boxes, as
# plan_arm's scene files) + trajectories.json {"trajectories": [{"scene": NAME, "waypoints": [[q1..q7], ...]}]};
# null generates household scenes with a hidden-preference expert (CHOMP with that cost).
_target_: learch_torch.tasks.arm.ArmTask
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: generate (data.generated)
  generated:
    num_train: 3            # scenes per split
    num_val: 2            # generated validation scenes
    num_test: 3           # generated test scenes
    problems_per_scene: 5   # demonstrated motions per scene
    config_noise: 0.1       # rad of noise on the 15 benchmark end configurations
    seed: 0               # seed of the generated scenes, problems and expert
preference: above         # hidden preference of the generated expert: above | clear | high; null: none (user data)
grid:                     # the elements: workspace voxels (centres carry the costs, trilinear between them)
  lower: [-0.6, -1.05, -0.45]  # m, lower corner (x, y, z) of the voxel grid
  upper: [1.2, 1.05, 1.45]  # m, upper corner of the voxel grid
  voxel: 0.06             # m, voxel edge of the cost grid
cost_weight: 0.6          # weight w of the learned cost functional in CHOMP's objective (the initial cost is 1)
loss_scale: 0.1           # loss l = loss_scale (1 - exp(-d^2 / loss_width^2)), d: distance to the demo body path;
                          # 0.1 chosen on validation seeds 1-2 (1.0, the initial cost, drove the costs to extremes)
loss_width: 0.1           # m
chomp:                    # the planner (expert, learner and plain CHOMP alike)
  waypoints: 16           # trajectory waypoints
  method: covariant       # covariant (CHOMP) | hmc (Hamiltonian Monte Carlo, thesis 10.2.3)
  iterations: 100         # CHOMP iterations every problem gets
  max_iterations: 200     # total budget: restarts go on past iterations until every problem is solved
  restart_every: 100      # a plan still colliding after this many iterations restarts perturbed (0: never)
  obstacle_weight: 60.0   # weight of the obstacle term in CHOMP's objective
  epsilon: 0.2            # m, width of the obstacle potential
  voxel: 0.05             # m, distance field
  margin: 0.0             # m, clearance a plan needs to count as collision-free
  init: line              # the straight line and its perturbed restarts (auto: RRT paths as the restarts)
  rrt_fallback: true      # a problem still colliding after the whole budget is planned once more from an
                          # RRT-Connect path; plans solved from the line stay as they were (docs/arm.md)
  rrt_margin: -0.02       # m, clearance the fallback RRT's test needs from the (conservative) distance field:
                          # with the optimiser's 0.01, 12 of 27 problems' 2 cm-clear ends read as colliding
  dtype: float32          # float32 | float64
  chains: 1               # chains per problem (the best collision-free one is returned)
  temperature: 1.0        # HMC (method: hmc): initial temperature T_0 of the velocity draws
  anneal: 0.98            # HMC: temperature factor per iteration since the chain's last (re)start
expert_chomp: {}          # the generated expert's own method/iterations/.../init/rrt_fallback (empty: the learner's
                          # CHOMP above without the RRT fallback: demonstrations are CHOMP from the straight line)
learner_defaults:         # learner options this task sets (conf/learner/exp_learch.yaml reads them; learner.X=... wins)
  novelty: 0.0            # exp LEARCH's novelty prior off: it made held-out arm plans worse (docs/arm.md)
  alpha0: 0.25            # exp LEARCH step size alpha0, chosen on validation data seeds 1-3 (docs/arm.md)
trainer_defaults:         # trainer options this task sets (conf/trainer/default.yaml reads them; trainer.X=... wins)
  monitor: val/path_distance_cm  # best.pt by body-path distance: the MMP objective falls as CHOMP's plans get worse
device: ${device}
