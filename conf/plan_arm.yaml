# learch-plan-arm: plan one arm motion with CHOMP and write its trajectory, pictures and curves.
#   learch-plan-arm start=table_near goal=shelf_high
#   learch-plan-arm start=[0,0,0,0,0,0,0] goal=cupboard_low arm.planner.config.method=hmc
#   learch-plan-arm start=table_near goal=shelf_high scene=my_scene.yaml
defaults:
  - arm: wam                    # conf/arm/wam.yaml: the planner (robot, scene, field, CHOMP, RRT, checks)
  - _self_

start: table_near               # a name from arm.planner.configurations, or a list of joint angles
goal: shelf_high          # a name from arm.planner.configurations, or a list of joint angles
init: null                      # line, rrt or auto (null: arm.planner.init)
scene: null                     # a YAML/JSON scene file (boxes, meshes) instead of arm.planner.scene
seed: 0                         # seed of the HMC noise, restart perturbations and RRT
frames: 9                       # arm poses drawn along the trajectory
threads: null                   # torch CPU threads while planning (null: arm.planner.threads)
out_dir: ${hydra:runtime.output_dir}  # folder for the trajectory, pictures and curves (default: the run folder)

hydra:
  run:
    dir: outputs/plan_arm/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
