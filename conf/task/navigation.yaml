# Overhead navigation (learch_torch/tasks/navigation). data.root: a folder with train/ val/ [test/] of
# NAME.png + NAME.json ({"paths": [[[row, col], ...], ...]}); null generates the default benchmark.
_target_: learch_torch.tasks.navigation.NavigationTask
data:
  root: null
  generated:
    num_train: 32
    num_val: 4
    num_test: 16
    size: 128
    paths_per_map: 3
    expert: road        # road | stealthy
    seed: 0
    min_distance: 0.5
sigmas: [1.0, 3.0, 5.0, 7.0, 9.0]
loss_radius: 3.0
loss_scale: 0.1       # margin in cost units (costs start at 1); chosen by a sweep over data seeds 1-3
connectivity: 8
match_radius: 3.0
device: ${device}
