"""Geo-referenced navigation data (``task.data.format=geo``, the optional ``geo`` extra: rasterio, pyproj).

A split folder holds, per world, ``NAME.tif`` (a GeoTIFF orthophoto or band stack: any band count and dtype,
with a CRS) and its demonstrations ``NAME.gpx`` and/or ``NAME.geojson`` (GPS tracks in any CRS, see
:mod:`~learch_torch.tasks.navigation.geo_paths`); optionally ``NAME.dem.tif``, a second raster of the same area
on any grid (an elevation model), resampled bilinearly onto the first one's grid and appended as a band, with a
slope band (degrees) after it when ``slope`` is set.

The features are computed from an (H, W, 3) uint8 RGB-like image, so three bands of the stack (raster bands,
then elevation, then slope; 1-based) are chosen by ``bands`` (default: the first three raster bands, or the
first one three times when there are fewer) and scaled to 0-255: an 8-bit band as it is, any other linearly
between its 2nd and 98th percentiles; nodata cells (the raster's mask) become 0. What was done is said in one
``note:`` per raster. Records are :class:`~learch_torch.tasks.navigation.folder.NavigationRecord`, as the
folder format gives.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.io.notes import note
from learch_torch.tasks.data_config import parse_fields, plain
from learch_torch.tasks.navigation.folder import NavigationRecord, check_path
from learch_torch.tasks.navigation.geo_paths import (
    TRACK_SUFFIXES,
    geo_module,
    parse_crs,
    track_paths,
)

RASTER_SUFFIXES = (".tif", ".tiff")
DEM_SUFFIX = ".dem"
FORMATS = ("folder", "geo")
GEO_QUERY_KEYS = ("start_xy", "goal_xy", "crs", "geo_out")


def require_geo() -> None:
    """A one-line ValueError naming the ``geo`` extra when rasterio or pyproj is missing."""
    geo_module("pyproj")
    geo_module("rasterio")


@dataclass(frozen=True)
class GeoOptions:
    """``task.data.geo``: how a GeoTIFF becomes the features' image and a track becomes cells.

    Args:
        bands: three (or one, replicated) 1-based band indices of the stack (raster bands, then elevation and
            slope when present); None: the first three raster bands (the first one thrice when fewer).
        slope: derive a slope band (degrees) from ``NAME.dem.tif``.
        track_crs: CRS of GeoJSON tracks without a ``crs`` member; None: WGS84 lon/lat (RFC 7946). GPX is
            always WGS84.
    """

    bands: tuple[int, ...] | None = None
    slope: bool = False
    track_crs: str | None = None

    def __post_init__(self) -> None:
        b = plain(self.bands)
        if b is not None:
            ok = isinstance(b, (list, tuple)) and len(b) in (1, 3)
            if not ok or not all(isinstance(i, int) and not isinstance(i, bool) and i >= 1 for i in b):
                raise ValueError(f"task.data.geo.bands must be null or 1 or 3 band numbers >= 1, got {b!r}")
            object.__setattr__(self, "bands", tuple(b))
        if not isinstance(self.slope, bool):
            raise ValueError(f"task.data.geo.slope must be true or false, got {self.slope!r}")
        if self.track_crs is not None:
            require_geo()
            parse_crs(self.track_crs, "task.data.geo.track_crs")


def data_source(format: str = "folder", geo: dict[str, Any] | None = None) -> tuple[str, GeoOptions]:
    """``task.data.format`` (``folder`` or ``geo``) and ``task.data.geo`` (:class:`GeoOptions` fields); the
    defaults of this signature are the only ones (conf/task/navigation.yaml says the same)."""
    if format not in FORMATS:
        raise ValueError(f"task.data.format must be one of {FORMATS}, got {format!r}")
    if format == "geo":
        require_geo()
    return format, parse_fields(GeoOptions, geo, "task.data.geo")


@dataclass(frozen=True)
class GeoImage:
    """The features' image of a GeoTIFF and its georeference (rasterio ``crs`` and affine ``transform``)."""

    image: np.ndarray
    crs: Any
    transform: Any
    bounds: tuple[float, float, float, float]


def _dem_file(path: Path, slope: bool) -> Path | None:
    """``NAME.dem.tif`` beside ``path`` when it exists (None otherwise; an error when ``slope`` needs it)."""
    dem_file = path.with_name(path.stem + DEM_SUFFIX + path.suffix)
    if dem_file.is_file():
        return dem_file
    if slope:
        raise ValueError(
            f"task.data.geo.slope=true needs {dem_file} (an elevation raster) beside {path.name}"
        )
    return None


def _dem_bands(path: Path, dem_file: Path, dst: Any, slope: bool) -> list[np.ndarray]:
    """Elevation (and slope) of ``dem_file`` on the grid of the open raster ``dst`` (whole arrays)."""
    rasterio, warp = geo_module("rasterio"), geo_module("rasterio.warp")
    Resampling, reproject = warp.Resampling, warp.reproject

    with rasterio.open(dem_file) as dem:
        if dem.crs is None:
            raise ValueError(f"{dem_file} has no CRS; assign one (gdal_edit.py -a_srs EPSG:...)")
        elev = np.full((dst.height, dst.width), np.nan, np.float64)
        reproject(
            source=dem.read(1, masked=True).astype(np.float64).filled(np.nan),
            destination=elev,
            src_transform=dem.transform,
            src_crs=dem.crs,
            dst_transform=dst.transform,
            dst_crs=dst.crs,
            src_nodata=np.nan,
            dst_nodata=np.nan,
            resampling=Resampling.bilinear,
        )
    bands = [elev]
    if slope:
        if dst.crs.is_geographic:
            raise ValueError(f"{path}: slope needs a projected CRS (metres), not {dst.crs.to_string()}")
        gy, gx = np.gradient(elev, abs(dst.transform.e), abs(dst.transform.a))
        bands.append(np.degrees(np.arctan(np.hypot(gx, gy))))
    return bands


WINDOW_ROWS = 512
"""Rows of the raster read at a time: memory beyond the (H, W, 3) uint8 image is a few windows of the bands."""
STATS_CELLS = 4_000_000
"""The 2nd-98th percentile stretch of a non-8-bit band is taken over the whole band up to this many cells, over a
decimated (nearest) read of about this many beyond (a 10,000 x 10,000 raster: every 5th row and column)."""


class _Bands:
    """The chosen bands of an open raster, read a window of rows at a time (raster bands from the file, the
    elevation and slope bands from their resampled arrays)."""

    def __init__(self, src: Any, chosen: tuple[int, ...], extra: list[np.ndarray]) -> None:
        self.src, self.chosen, self.extra = src, chosen, extra
        self.step = max(1, int(np.ceil(np.sqrt(src.height * src.width / STATS_CELLS))))

    def rows(self, r0: int, r1: int) -> list[np.ndarray]:
        """The chosen bands' rows ``[r0, r1)`` as float64 with NaN at nodata."""
        window = geo_module("rasterio.windows").Window(0, r0, self.src.width, r1 - r0)
        return [
            self.src.read(b, window=window, masked=True).astype(np.float64).filled(np.nan)
            if b <= self.src.count
            else self.extra[b - self.src.count - 1][r0:r1]
            for b in self.chosen
        ]

    def sample(self) -> list[np.ndarray]:
        """The chosen bands at every ``step``-th row and column (all of them when ``step`` is 1)."""
        if self.step == 1:
            return self.rows(0, self.src.height)
        shape = (-(-self.src.height // self.step), -(-self.src.width // self.step))
        nearest = geo_module("rasterio.enums").Resampling.nearest
        return [
            self.src.read(b, out_shape=shape, masked=True, resampling=nearest)
            .astype(np.float64)
            .filled(np.nan)
            if b <= self.src.count
            else self.extra[b - self.src.count - 1][:: self.step, :: self.step][: shape[0], : shape[1]]
            for b in self.chosen
        ]


def _stretch(values: np.ndarray, dtype: str) -> tuple[float, float] | None:
    """(lo, hi) of a band's 0-255 stretch (its 2nd and 98th percentiles); None for an 8-bit band (kept)."""
    if dtype == "uint8":
        return None
    lo, hi = np.percentile(values, [2, 98]) if values.size else (0.0, 0.0)
    return float(lo), float(hi)


def _to_uint8(band: np.ndarray, valid: np.ndarray, stretch: tuple[float, float] | None) -> np.ndarray:
    """A band as uint8: 8-bit values kept, others stretched linearly from ``stretch`` to 0-255; 0 where invalid."""
    if stretch is None:
        return np.where(valid, band, 0).astype(np.uint8)
    lo, hi = stretch
    scaled = np.clip((band - lo) / (hi - lo) * 255.0, 0, 255) if hi > lo else np.zeros_like(band)
    return np.where(valid, np.floor(scaled + 0.5), 0).astype(np.uint8)


def read_geo_image(path: str | Path, options: GeoOptions) -> GeoImage:
    """The (H, W, 3) uint8 features' image of a GeoTIFF (see the module doc), with a note of what was done.

    The raster is read :data:`WINDOW_ROWS` rows at a time, only its chosen bands, so a 10,000 x 10,000 stack
    needs the 300 MB image and a few windows, not the stack in float64 (an elevation raster, when chosen, is
    resampled whole)."""
    require_geo()
    rasterio = geo_module("rasterio")
    RasterioIOError = geo_module("rasterio.errors").RasterioIOError

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"raster {path} does not exist")
    try:
        src = rasterio.open(path)
    except RasterioIOError as exc:
        raise ValueError(f"{path} is not a readable raster ({str(exc).splitlines()[0]})") from None
    with src:
        if src.crs is None:
            raise ValueError(
                f"{path} has no CRS; assign one (gdal_edit.py -a_srs EPSG:...) or use format folder"
            )
        count, dtypes = src.count, list(src.dtypes)
        dem_file = _dem_file(path, options.slope)
        names = ([] if dem_file is None else ["elevation"]) + (["slope"] if options.slope else [])
        n = count + len(names)
        chosen = options.bands or ((1, 2, 3) if count >= 3 else (1,))
        for b in chosen:
            if b > n:
                raise ValueError(
                    f"task.data.geo.bands: band {b} does not exist in {path} ({count} raster bands"
                    f"{''.join(', ' + x for x in names)}: {n} in all)"
                )
        extra = _dem_bands(path, dem_file, src, options.slope) if dem_file is not None else []
        kinds = [dtypes[b - 1] if b <= count else "float64" for b in chosen]
        bands = _Bands(src, tuple(chosen), extra)
        sample = bands.sample()
        ok = np.logical_and.reduce([np.isfinite(x) for x in sample])
        stretches = [_stretch(x[ok], kind) for x, kind in zip(sample, kinds, strict=True)]
        del sample, ok
        image = np.empty((src.height, src.width, len(chosen)), np.uint8)
        nodata = 0
        for r0 in range(0, src.height, WINDOW_ROWS):
            rows = bands.rows(r0, min(src.height, r0 + WINDOW_ROWS))
            valid = np.logical_and.reduce([np.isfinite(x) for x in rows])
            nodata += int((~valid).sum())
            for k, (x, st) in enumerate(zip(rows, stretches, strict=True)):
                image[r0 : r0 + len(valid), :, k] = _to_uint8(x, valid, st)
        crs, transform, bounds = src.crs, src.transform, tuple(src.bounds)
    if len(chosen) == 1:
        image = np.repeat(image, 3, axis=2)
    done = [
        f"band {b} " + ("kept" if st is None else f"{st[0]:.4g}..{st[1]:.4g} -> 0..255")
        for b, st in zip(chosen, stretches, strict=True)
    ]
    how = "; ".join(done) if any(st is not None for st in stretches) else f"bands {list(chosen)} kept"
    if bands.step > 1 and any(st is not None for st in stretches):
        how += f" (percentiles of one row and column in {bands.step})"
    note(
        f"{path}: {n} bands ({', '.join(dtypes + ['float64'] * len(names))}); the features' RGB: {how}"
        + (f"; {nodata} nodata cells set to 0" if nodata else "")
    )
    return GeoImage(np.ascontiguousarray(image), crs, transform, bounds)  # type: ignore[arg-type]


def _worlds(folder: Path) -> tuple[dict[str, Path], dict[str, list[Path]]]:
    rasters: dict[str, Path] = {}
    tracks: dict[str, list[Path]] = {}
    other = []
    for f in sorted(folder.iterdir()):
        if f.name.startswith(".") or not f.is_file():
            continue
        suffix = f.suffix.lower()
        if suffix in RASTER_SUFFIXES and not f.stem.endswith(DEM_SUFFIX):
            if f.stem in rasters:
                raise ValueError(f"{rasters[f.stem]} and {f.name} share the name {f.stem!r}; keep one raster")
            rasters[f.stem] = f
        elif suffix in TRACK_SUFFIXES:
            tracks.setdefault(f.stem, []).append(f)
        elif suffix not in RASTER_SUFFIXES:
            other.append(f.name)
    if other:
        note(
            f"{folder}: ignored {len(other)} files that are not NAME.tif, NAME.dem.tif, NAME.gpx or NAME.geojson"
        )
    return rasters, tracks


def read_geo_split(root: str | Path, split: str, options: GeoOptions | None = None) -> list[NavigationRecord]:
    """All records of ``root/split`` in the geo format, sorted by name (one-line errors naming the file)."""
    require_geo()
    options = options or GeoOptions()
    folder = Path(root) / split
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} does not exist: a geo data root holds train/ and val/ (and test/)")
    rasters, tracks = _worlds(folder)
    for stem, files in tracks.items():
        if stem not in rasters:
            raise FileNotFoundError(
                f"{files[0]} has no raster {stem}.tif beside it; add it or move the file out"
            )
    records = []
    for stem, raster in rasters.items():
        if stem not in tracks:
            raise FileNotFoundError(f"{raster} has no demonstrations {stem}.gpx or {stem}.geojson beside it")
        geo = read_geo_image(raster, options)
        shape = geo.image.shape[:2]
        paths = [
            check_path(p, shape, f"{f} path {i}")
            for f in tracks[stem]
            for i, p in enumerate(
                track_paths(f, geo.crs, geo.transform, shape, geo.bounds, options.track_crs)
            )
        ]
        records.append(NavigationRecord(stem, geo.image, paths))
    if not records:
        raise ValueError(f"{folder} holds no NAME.tif + NAME.gpx/NAME.geojson worlds")
    return records


def write_costmap_tif(target: Path, costs: np.ndarray, geo: GeoImage) -> Path:
    """The (H, W) learned costs as a float32 GeoTIFF with the raster's CRS and transform."""
    rasterio = geo_module("rasterio")

    h, w = costs.shape
    with rasterio.open(
        target,
        "w",
        driver="GTiff",
        height=h,
        width=w,
        count=1,
        dtype="float32",
        crs=geo.crs,
        transform=geo.transform,
    ) as dst:
        dst.write(costs.astype(np.float32), 1)
    return target


def cells_to_xy(cells: np.ndarray, transform: Any) -> np.ndarray:
    """(K, 2) world x, y of the centres of [row, col] cells under an affine transform."""
    c, r = cells[:, 1] + 0.5, cells[:, 0] + 0.5
    return np.stack(
        [transform.a * c + transform.b * r + transform.c, transform.d * c + transform.e * r + transform.f], 1
    )


def write_path_geojson(target: Path, cells: np.ndarray, geo: GeoImage, cost: float) -> Path:
    """The planned path as a GeoJSON LineString through its cells' centres in the raster's CRS (named in a
    ``crs`` member, as GDAL and QGIS read it)."""
    doc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": geo.crs.to_string()}},
        "features": [
            {
                "type": "Feature",
                "properties": {"cost": cost, "cells": len(cells)},
                "geometry": {"type": "LineString", "coordinates": cells_to_xy(cells, geo.transform).tolist()},
            }
        ],
    }
    target.write_text(json.dumps(doc))
    return target
