"""Geo-referenced navigation data (``task.data.format=geo``): GeoTIFF rasters and GPX/GeoJSON tracks read as
cell paths, and predictions that keep the georeference (a cost map GeoTIFF, a GeoJSON path)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio", reason="the geo extra (pip install -e '.[geo]') is not installed")
pyproj = pytest.importorskip("pyproj", reason="the geo extra (pip install -e '.[geo]') is not installed")

from rasterio.transform import Affine  # noqa: E402

from learch_torch.io.notes import DataNote  # noqa: E402
from learch_torch.tasks.navigation import NavigationTask  # noqa: E402
from learch_torch.tasks.navigation.geo import GeoOptions, data_source, read_geo_split  # noqa: E402
from learch_torch.tasks.navigation.geo_paths import line_cells  # noqa: E402

UTM = "EPSG:32632"
TRANSFORM = Affine(10.0, 0.0, 500000.0, 0.0, -10.0, 5000000.0)  # 10 m cells, north up
SHAPE = (40, 48)


def write_raster(path: Path, seed: int = 0, crs: str | None = UTM, count: int = 3) -> None:
    """A (count, 40, 48) uint8 raster: grass with a grey road along row 20 and a road down column 10."""
    rng = np.random.default_rng(seed)
    img = np.stack([np.full(SHAPE, v, np.uint8) for v in (60, 150, 95)][:count])
    img = (img + rng.integers(0, 20, img.shape)).astype(np.uint8)
    img[:, 19:22, :] = 125
    img[:, :, 9:12] = 125
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=SHAPE[0],
        width=SHAPE[1],
        count=count,
        dtype="uint8",
        crs=crs,
        transform=TRANSFORM,
    ) as dst:
        dst.write(img)


def write_bands(path: Path, bands: np.ndarray, nodata: float) -> Path:
    """A (count, 40, 48) raster of any dtype with a nodata value, in UTM on the tests' grid."""
    profile = {"driver": "GTiff", "height": SHAPE[0], "width": SHAPE[1], "count": len(bands)}
    with rasterio.open(
        path, "w", **profile, dtype=str(bands.dtype), crs=UTM, transform=TRANSFORM, nodata=nodata
    ) as dst:
        dst.write(bands)
    return path


def cell_lonlat(cells: np.ndarray) -> np.ndarray:
    """WGS84 lon/lat of the centres of [row, col] cells (affine by hand, then pyproj)."""
    x = 500000.0 + 10.0 * (cells[:, 1] + 0.5)
    y = 5000000.0 - 10.0 * (cells[:, 0] + 0.5)
    lon, lat = pyproj.Transformer.from_crs(UTM, "EPSG:4326", always_xy=True).transform(x, y)
    return np.stack([lon, lat], 1)


def write_gpx(path: Path, lonlat: np.ndarray) -> None:
    pts = "".join(f'<trkpt lat="{lat:.10f}" lon="{lon:.10f}"/>' for lon, lat in lonlat)
    path.write_text(
        '<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1">'
        f"<trk><trkseg>{pts}</trkseg></trk></gpx>"
    )


def road_cells() -> np.ndarray:
    """Down column 10 from row 2 to row 20, then east along row 20 to column 44 (8-neighbour steps)."""
    down = [(r, 10) for r in range(2, 21)]
    east = [(20, c) for c in range(11, 45)]
    return np.asarray(down + east, np.int64)


def make_root(root: Path) -> Path:
    for split, n in (("train", 2), ("val", 1)):
        (root / split).mkdir(parents=True)
        for k in range(n):
            write_raster(root / split / f"w{k}.tif", seed=k)
            write_gpx(root / split / f"w{k}.gpx", cell_lonlat(road_cells()))
    return root


def independent_cells(lonlat: np.ndarray) -> np.ndarray:
    """pyproj to UTM, then the inverse of the north-up affine by hand."""
    x, y = pyproj.Transformer.from_crs("EPSG:4326", UTM, always_xy=True).transform(lonlat[:, 0], lonlat[:, 1])
    col = np.floor((np.asarray(x) - 500000.0) / 10.0)
    row = np.floor((5000000.0 - np.asarray(y)) / 10.0)
    return np.stack([row, col], 1).astype(np.int64)


def test_track_on_cell_centres_reads_as_those_cells(tmp_path):
    root = make_root(tmp_path / "d")
    recs = read_geo_split(root, "train")
    assert [r.name for r in recs] == ["w0", "w1"]
    assert recs[0].image.shape == (*SHAPE, 3) and recs[0].image.dtype == np.uint8
    expected = independent_cells(cell_lonlat(road_cells()))
    np.testing.assert_array_equal(expected, road_cells())
    assert len(recs[0].paths) == 1
    np.testing.assert_array_equal(recs[0].paths[0], expected)


def test_sparse_geojson_track_is_gap_filled_clipped_and_deduplicated(tmp_path):
    folder = tmp_path / "d" / "train"
    folder.mkdir(parents=True)
    write_raster(folder / "w.tif")
    corners = np.asarray([[2, 10], [2, 10], [20, 10], [20, 44]])
    x = 500000.0 + 10.0 * (corners[:, 1] + 0.5)
    y = 5000000.0 - 10.0 * (corners[:, 0] + 0.5)
    xy = np.stack([x, y], 1).tolist() + [[500000.0 + 10.0 * 60, 5000000.0 - 10.0 * 20.5]]  # last one outside
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": UTM}},
        "features": [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": xy}}],
    }
    (folder / "w.geojson").write_text(json.dumps(doc))
    with pytest.warns(DataNote) as notes:
        (rec,) = read_geo_split(tmp_path / "d", "train")
    np.testing.assert_array_equal(rec.paths[0], road_cells())
    err = " ".join(str(n.message) for n in notes)
    assert "1 points outside the raster clipped" in err and "1 points in the cell" in err
    assert f"{len(road_cells()) - 3} cells filled" in err


def test_line_cells_are_8_connected_and_end_at_the_points():
    cells = np.asarray([[0, 0], [3, 7], [-2, 1], [-2, 2]])
    path = line_cells(cells)
    steps = np.abs(np.diff(path, axis=0)).max(axis=1)
    assert (steps == 1).all()
    for c in cells:
        assert (path == c).all(axis=1).any()
    np.testing.assert_array_equal(path[[0, -1]], cells[[0, -1]])


def test_track_outside_the_raster_is_one_line_error(tmp_path):
    folder = tmp_path / "d" / "train"
    folder.mkdir(parents=True)
    write_raster(folder / "w.tif")
    write_gpx(folder / "w.gpx", cell_lonlat(road_cells() + 500))
    with pytest.raises(
        ValueError, match=r"w.gpx: no track crosses the raster \(53 of 53 points outside"
    ) as e:
        read_geo_split(tmp_path / "d", "train")
    assert "\n" not in str(e.value)


def test_raster_without_crs_and_bad_crs_are_one_line_errors(tmp_path):
    folder = tmp_path / "d" / "train"
    folder.mkdir(parents=True)
    write_raster(folder / "w.tif", crs=None)
    write_gpx(folder / "w.gpx", cell_lonlat(road_cells()))
    with pytest.raises(ValueError, match=r"w.tif has no CRS; assign one"):
        read_geo_split(tmp_path / "d", "train")
    write_raster(folder / "w.tif")
    (folder / "w.gpx").unlink()
    doc = {"type": "LineString", "coordinates": [[500105.0, 4999795.0], [500115.0, 4999795.0]]}
    (folder / "w.geojson").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"w.geojson: coordinates such as .* are not lon/lat.*track_crs"):
        read_geo_split(tmp_path / "d", "train")
    doc["crs"] = {"type": "name", "properties": {"name": "EPSG:99999999"}}
    (folder / "w.geojson").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"w.geojson: CRS 'EPSG:99999999' is not understood"):
        read_geo_split(tmp_path / "d", "train")
    with pytest.raises(ValueError, match=r"task.data.geo.track_crs: CRS 'nowhere' is not understood"):
        GeoOptions(track_crs="nowhere")


def test_missing_band_and_bad_options_are_one_line_errors(tmp_path):
    root = make_root(tmp_path / "d")
    with pytest.raises(
        ValueError, match=r"task.data.geo.bands: band 4 does not exist in .*w0.tif \(3 raster bands"
    ):
        read_geo_split(root, "train", GeoOptions(bands=(1, 2, 4)))
    with pytest.raises(ValueError, match=r"task.data.geo.bands must be null or 1 or 3 band numbers"):
        GeoOptions(bands=(1, 2))
    with pytest.raises(ValueError, match=r"task.data.format must be one of \('folder', 'geo'\), got 'tif'"):
        data_source(format="tif")
    with pytest.raises(ValueError, match=r"task.data.format=geo reads task.data.root=DIR"):
        NavigationTask(data={"format": "geo"})
    with pytest.raises(ValueError, match=r"slope=true needs .*w0.dem.tif"):
        read_geo_split(root, "train", GeoOptions(slope=True))


def test_dem_on_another_grid_is_resampled_and_gives_a_slope_band(tmp_path):
    root = make_root(tmp_path / "d")
    # a plane rising 1 m per 10 m eastwards, on a 20 m grid with another origin
    dem = np.tile(np.arange(40, dtype=np.float32) * 2.0, (30, 1))
    for name in ("w0", "w1"):
        with rasterio.open(
            root / "train" / f"{name}.dem.tif",
            "w",
            driver="GTiff",
            height=30,
            width=40,
            count=1,
            dtype="float32",
            crs=UTM,
            transform=Affine(20.0, 0.0, 499900.0, 0.0, -20.0, 5000100.0),
        ) as dst:
            dst.write(dem, 1)
    recs = read_geo_split(root, "train", GeoOptions(bands=(1, 4, 5), slope=True))
    img = recs[0].image
    assert img.shape == (*SHAPE, 3)
    assert (np.diff(img[5, 2:-2, 1].astype(int)) >= 0).all()  # elevation rises eastwards
    inner = img[2:-2, 2:-2, 2]
    assert inner.max() - inner.min() <= 1  # constant slope of atan(0.1)


def test_conf_says_the_signature_defaults():
    import inspect

    import yaml

    conf = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf/task/navigation.yaml").read_text())
    assert conf["data"]["format"] == inspect.signature(data_source).parameters["format"].default
    assert conf["data"]["geo"] == {k: getattr(GeoOptions(), k) for k in ("bands", "slope", "track_crs")}


def test_train_then_predict_keeps_the_georeference(tmp_path, monkeypatch):
    from hydra import compose, initialize_config_dir

    from learch_torch.apps.common import load_trained
    from learch_torch.apps.train import train
    from learch_torch.cli import CONFIG_DIR

    root = make_root(tmp_path / "d")
    write_raster(tmp_path / "query.tif", seed=5)
    monkeypatch.chdir(tmp_path)
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("train", overrides=[
            f"task.data.root={root}", "task.data.format=geo", "trainer.iterations=1", "regressor.members=1",
            "regressor.steps=20", "trainer.checkpoint_dir=run/checkpoints", "logger=none",
        ])  # fmt: skip
    train(cfg, run_dir="run")
    trained = load_trained("run/checkpoints/last.pt", device="cpu")
    task, model = trained.task, trained.model
    assert isinstance(task, NavigationTask) and task.format == "geo"
    lon, lat = cell_lonlat(np.asarray([[2, 10]]))[0]
    pred = task.predict(
        model,
        {
            "image": "query.tif",
            "start_xy": [lon, lat],
            "crs": "EPSG:4326",
            "goal": [20, 44],
            "geo_out": str(tmp_path / "out"),
        },
        base_dir=tmp_path,
    )
    assert pred.answer["path"][0] == [2, 10] and pred.answer["path"][-1] == [20, 44]
    with rasterio.open(tmp_path / "out" / "query_costmap.tif") as src:
        assert src.crs == rasterio.crs.CRS.from_string(UTM) and src.transform == TRANSFORM
        assert src.shape == SHAPE and np.isfinite(src.read(1)).all()
    doc = json.loads((tmp_path / "out" / "query_path.geojson").read_text())
    xy = np.asarray(doc["features"][0]["geometry"]["coordinates"])
    assert doc["crs"]["properties"]["name"] == UTM
    left, bottom, right, top = 500000.0, 5000000.0 - 400.0, 500000.0 + 480.0, 5000000.0
    assert ((xy[:, 0] > left) & (xy[:, 0] < right) & (xy[:, 1] > bottom) & (xy[:, 1] < top)).all()
    np.testing.assert_allclose(xy[0], [500105.0, 4999975.0])
    with pytest.raises(ValueError, match=r"goal_xy=\[0.0, 0.0\] .* lies outside the raster"):
        task.predict(
            model, {"image": "query.tif", "start": [2, 10], "goal_xy": [0.0, 0.0]}, base_dir=tmp_path
        )


def test_16_bit_band_with_nodata_is_stretched_and_masked(tmp_path):
    folder = tmp_path / "d" / "train"
    folder.mkdir(parents=True)
    vals = np.tile(np.arange(SHAPE[1], dtype=np.uint16) * 100, (SHAPE[0], 1))  # 0..4700 eastwards
    vals[0, :5] = 65535
    write_bands(folder / "w.tif", vals[None], nodata=65535)
    write_gpx(folder / "w.gpx", cell_lonlat(road_cells()))
    with pytest.warns(
        DataNote, match=r"1 bands \(uint16\); the features' RGB: band 1 .* -> 0..255; 5 nodata"
    ):
        (rec,) = read_geo_split(tmp_path / "d", "train")
    img = rec.image.astype(int)
    assert (img[..., 0] == img[..., 1]).all() and (img[..., 0] == img[..., 2]).all()
    assert (img[0, :5, 0] == 0).all()
    lo, hi = np.percentile(vals[vals != 65535], [2, 98])
    expected = np.floor(np.clip((vals[5].astype(float) - lo) / (hi - lo) * 255, 0, 255) + 0.5)
    np.testing.assert_array_equal(img[5, :, 0], expected)


def test_queries_need_one_start_and_geo_keys_need_a_geo_model(tmp_path):
    from learch_torch.core.cost_function import CostFunction

    root = make_root(tmp_path / "d")
    geo_task = NavigationTask(data={"root": str(root), "format": "geo"})
    model = CostFunction.__new__(CostFunction)  # never evaluated: the query is refused first
    q = {"image": str(root / "train" / "w0.tif"), "goal": [20, 44]}
    with pytest.raises(ValueError, match=r"give start=\[r,c\] or start_xy=\[x,y\] \(got neither\)"):
        geo_task.predict(model, q)
    with pytest.raises(ValueError, match=r"give start=\[r,c\] or start_xy=\[x,y\] \(got both\)"):
        geo_task.predict(model, {**q, "start": [2, 10], "start_xy": [500105.0, 4999975.0]})
    with pytest.raises(ValueError, match=r"\['start_xy'\] need a model trained with task.data.format=geo"):
        NavigationTask().predict(model, {**q, "start": [2, 10], "start_xy": [500105.0, 4999975.0]})


def test_without_the_extra_one_line_names_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "rasterio", None)  # import rasterio now raises ImportError
    with pytest.raises(ValueError, match=r"needs rasterio and pyproj: pip install -e '\.\[geo\]'$"):
        NavigationTask(data={"root": "somewhere", "format": "geo"})
    assert NavigationTask().format == "folder"  # the default install reads folders as before


def test_windowed_read_equals_the_whole_band_formula_and_large_rasters_sample_their_percentiles(
    tmp_path, monkeypatch
):
    from learch_torch.tasks.navigation import geo

    rng = np.random.default_rng(3)
    vals = rng.normal(1000.0, 300.0, (3, *SHAPE)).astype(np.float32)
    vals[1, 7, 3:9] = np.nan  # nodata in one band: masked in all three
    path = write_bands(tmp_path / "w.tif", vals, nodata=np.nan)
    valid = np.isfinite(vals).all(axis=0)
    expected = np.zeros((*SHAPE, 3), np.uint8)
    for k in range(3):  # the stretch of the module docstring, over the whole band at once
        lo, hi = np.percentile(vals[k][valid].astype(np.float64), [2, 98])
        scaled = np.floor(np.clip((vals[k].astype(np.float64) - lo) / (hi - lo) * 255.0, 0, 255) + 0.5)
        expected[..., k] = np.where(valid, scaled, 0)
    monkeypatch.setattr(geo, "WINDOW_ROWS", 7)  # 40 rows in 6 windows, the last one short
    with pytest.warns(DataNote, match=r"6 nodata cells set to 0"):
        image = geo.read_geo_image(path, GeoOptions()).image
    np.testing.assert_array_equal(image, expected)
    monkeypatch.setattr(geo, "STATS_CELLS", 500)  # 1,920 cells: percentiles of every 2nd row and column
    with pytest.warns(DataNote, match=r"percentiles of one row and column in 2\)"):
        sampled = geo.read_geo_image(path, GeoOptions()).image
    assert np.abs(sampled.astype(int) - expected).max() <= 12  # the percentiles of a quarter of the cells
    assert (sampled[~valid] == 0).all()
