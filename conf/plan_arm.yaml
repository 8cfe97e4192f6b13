# scripts/plan_arm.py: plan one arm motion with CHOMP and write its trajectory, pictures and curves.
#   python scripts/plan_arm.py start=table_near goal=shelf_high
#   python scripts/plan_arm.py start=[0,0,0,0,0,0,0] goal=cupboard_low task.planner.config.method=hmc
defaults:
  - task: arm
  - _self_

start: table_near               # a name from task.planner.configurations, or a list of joint angles
goal: shelf_high
seed: 0                         # HMC noise seed
frames: 9                       # arm poses drawn along the trajectory
threads: 0                      # torch CPU threads (0: torch's default)
out_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/plan_arm/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
