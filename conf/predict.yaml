# learch-predict / scripts/predict.py: answer queries with a trained cost function, from its checkpoint alone.
#   python scripts/predict.py checkpoint=CK image=IMG.png start=[r,c] goal=[r,c] out_dir=DIR
#   python scripts/predict.py checkpoint=CK queries=Q.json out_dir=DIR
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???       # a .pt file written by learch-train or learch-distill (e.g. RUN/checkpoints/best.pt)
queries: null         # a JSON list of query objects (the task's keys below); relative files resolve beside it
out_dir: predictions  # folder for prediction(s).json and the pictures (created if missing)
overwrite: false      # replace answers and pictures an earlier prediction left in out_dir
device: cpu           # where the cost function runs: cpu, cuda or cuda:N (features and planning stay on the CPU)
# Single-query keys: give those of the checkpoint's task (null keys are not passed to it).
# navigation
image: null           # overhead image file (PNG/JPEG; grayscale, RGBA and 16-bit are converted, with a note)
start: null           # [row, col] start cell
goal: null            # [row, col] goal cell
# footstep
heights: null         # (H, W) float32 height map in metres, a .npy file
cell_size: null       # metres per height-map cell (must equal the trained task.cell_size; null: the task's)
stance: null          # the four feet [[x, y], [x, y], [x, y], [x, y]] in metres
heading: null         # body heading in radians
foot: null            # which foot moves next (0-3)
steps: null           # closed-loop rollout steps K (null or 0: only the next foothold)
# grasp
object: null          # the object's mesh file (.obj, .stl or .ply)
approach: null        # approach direction of the hand [x, y, z], towards the object centre
# pedestrian (goal: the [row, col] cell the person walks to, as above)
map: null             # occupancy map PNG (0 obstacle, 255 free)
observed: null        # the observed track prefix [[r, c], ...], 8-connected
horizon: null         # steps of the predicted occupancy and sampled futures
# taxi
trip: null            # the intersections driven so far [i, j, ...]
destination: null     # the destination intersection
# arm (start, goal: a configuration name of conf/arm/wam.yaml or [q1, ..., q7] joint angles in rad, as above)
scene: null           # a scene file (YAML/JSON boxes, as plan_arm's scene=); null: the benchmark's household scene

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
