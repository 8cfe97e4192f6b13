# Arm planner settings (thesis chapter 10): a 7-DOF Barrett WAM among household furniture, planned by CHOMP.
# Everything is built by one object, learch_torch.chomp.ArmPlanner, from the entries below. Used by
# conf/plan_arm.yaml (defaults: arm: wam) and scripts/bench_chomp.py. The learning task through CHOMP is
# task=arm (conf/task/arm.yaml, learch_torch/tasks/arm).
name: wam
planner:
  _target_: learch_torch.chomp.ArmPlanner
  dtype: float32                # float32 or float64
  device: auto                  # auto (CUDA where present), cpu, cuda, ...
  upsample: 4                   # dense check: configurations per waypoint interval
  margin: 0.0                   # dense check: success needs a clearance above this (m)
  init: auto                    # line, rrt (RRT-Connect + shortcuts) or auto (line; RRT for the restarts)
  threads: auto                 # torch threads while planning: auto (the cores others leave free, per plan), N, or 0 (torch default); docs/arm.md
  voxel: 0.044                  # voxel edge of a fitted grid (grid: null)
  robot:
    _target_: learch_torch.chomp.ArmRobot.from_urdf
    path: null                  # null: the shipped data/urdf/wam.urdf
    end_link: wam/hand
    body: null                  # null: learch_torch.chomp.WAM_BODY (list of {link, start, end, radius, points, shape})
  scene:                        # or {_target_: learch_torch.chomp.load_scene, path: my_scene.yaml}
    _target_: learch_torch.chomp.household_scene
  grid:                         # voxel grid of the signed distance field (50^3 as in the thesis); null: fitted
    _target_: learch_torch.chomp.VoxelGrid
    lower: [-0.7, -1.1, -0.8]
    size: 2.2
    resolution: 50
  prior:                        # Eq. 10.1: weights of squared velocity, acceleration, ...
    _target_: learch_torch.chomp.SmoothnessPrior
    waypoints: 40
    weights: [1.0, 0.0]
  objective:                    # learch_torch.chomp.ChompObjective keyword arguments
    obstacle_weight: 30.0  # w_obs: weight of the obstacle term (U = prior + w_obs * obstacle)
    epsilon: 0.2                # potential width of Fig. 10.3 (m)
    gradient: functional        # functional (Eq. 10.9) or discrete (exact gradient of 10.2.6)
    heuristic: true             # collision heuristic of 10.3.1
    speed_floor: 0.05     # workspace speed below which ||x'|| is floored in the functional gradient
  config:
    _target_: learch_torch.chomp.ChompConfig
    method: covariant           # covariant, hmc or euclidean
    iterations: 400             # every problem gets these
    max_iterations: 2000        # total budget: restarts go on past iterations until every problem is solved
    chains: 1                   # chains per problem in the batch; the best collision-free one is returned
    step: 0.01                  # 1/lambda
    solver: cholesky            # cholesky, banded or dense
    projection_iterations: 10
    leapfrog_step: null         # null: sqrt(2 step)
    temperature: 1.0
    anneal: 0.98
    resample_every: 5
    restart_every: 200          # a chain still colliding after this many iterations restarts (0: never)
    perturbation: 0.5           # temperature of the smooth noise a restarted descent chain starts from
    free_margin: 0.01
    keep_best: true
  rrt:
    _target_: learch_torch.chomp.RRTConfig
    max_iterations: 5000         # extend-connect rounds
    step: 0.5                   # rad
    resolution: 0.04            # rad between tested configurations along an edge
    connect_steps: 8
    shortcut_rounds: 60
    samples: 121
    checker: exact              # RRT validity test: exact (dense check's clearance > max(margin, free_margin)) or model (CHOMP's field)
  configurations:               # the 15 end configurations of the benchmark (rad), collision-free, within limits
    home: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    table_near: [0.24, 0.857, -0.39, 2.343, -1.367, -0.293, 0.306]
    table_far: [0.312, 1.419, -1.136, 0.697, -2.098, -1.278, -0.896]
    table_left: [0.514, 0.905, -0.153, 1.891, -2.804, -0.371, -0.077]
    table_right: [-0.423, 0.873, -0.187, 2.059, -2.183, -0.247, 0.018]
    table_side: [0.555, 1.414, -0.769, 2.02, -2.843, 1.469, 0.091]
    shelf_low: [0.635, 1.735, 0.613, 1.434, -0.965, -1.102, -0.184]
    shelf_mid: [0.458, 1.229, 0.893, 1.759, -0.683, -0.796, 0.065]
    shelf_high: [0.52, 0.708, 0.775, 1.431, -1.072, -0.412, -0.168]
    shelf_top: [1.04, 0.635, -0.499, 0.308, -1.926, -0.856, -0.097]
    cupboard_low: [-0.522, 0.925, -0.712, 1.736, -2.407, 0.803, 0.238]
    cupboard_high: [-0.666, 0.595, -0.483, 1.176, -1.583, 0.476, -0.573]
    handover: [0.722, 0.612, -0.562, 2.436, -2.913, 1.335, -0.113]
    side_low: [-1.634, 1.833, 0.106, 1.363, -2.062, 0.117, -0.232]
    high_front: [0.551, -0.128, -0.446, 1.674, -1.908, 0.086, -0.085]
