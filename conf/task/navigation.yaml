# Overhead navigation (learch_torch/tasks/navigation). data.root: a folder with train/ val/ [test/] of
# NAME.png + NAME.json ({"paths": [[[row, col], ...], ...]}); null generates the default benchmark.
_target_: learch_torch.tasks.navigation.NavigationTask
data:
  root: null              # a folder of train/ val/ [test/] (the format above); null: generate the benchmark (data.generated)
  format: folder          # folder (the format above) | geo: NAME.tif GeoTIFF + NAME.gpx/NAME.geojson tracks (docs/navigation_geo.md; pip install -e '.[geo]')
  geo:                    # format=geo only
    bands: null           # 3 (or 1) 1-based bands of the stack (raster bands, then elevation, slope) as the features' RGB; null: bands 1-3
    slope: false          # add a slope band (degrees) derived from NAME.dem.tif (resampled onto NAME.tif's grid)
    track_crs: null       # CRS of GeoJSON tracks without a crs member (e.g. EPSG:32632); null: WGS84 lon/lat. GPX is WGS84
  generated:
    num_train: 32         # generated training maps
    num_val: 4            # generated validation maps
    num_test: 16          # generated test maps
    size: 128             # side of each generated map (cells = pixels)
    paths_per_map: 3      # demonstrated paths per generated map
    expert: road        # road | stealthy
    seed: 0               # seed of the generated worlds and expert paths
    min_distance: 0.5     # start-goal separation as a fraction of size
    world: classic        # classic (the default benchmark) | aerial (rendered aerial imagery: textures, shadows, illumination; docs/navigation.md)
features: engineered  # engineered (colour, blurs over sigmas, gradients, texture) | pixels (the raw image bands, for regressor=cnn)
sigmas: [1.0, 3.0, 5.0, 7.0, 9.0]
loss_radius: 3.0
loss_scale: 0.1       # margin in cost units (costs start at 1); chosen by a sweep over data seeds 1-3
connectivity: 8
match_radius: 3.0
device: ${device}
