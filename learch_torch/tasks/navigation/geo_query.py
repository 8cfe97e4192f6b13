"""Prediction on a GeoTIFF (``task.data.format=geo``): start and goal as cells or as world coordinates, and the
outputs that keep the georeference (the learned cost map as a GeoTIFF, the planned path as GeoJSON).

Query keys beyond ``image``: ``start``/``goal`` ``[row, col]`` cells, or ``start_xy``/``goal_xy`` ``[x, y]`` in
the raster's CRS (or in ``crs``, e.g. ``EPSG:4326`` for ``[lon, lat]``); ``geo_out`` a folder where
``STEM_costmap.tif`` and ``STEM_path.geojson`` are written (``learch-predict`` writes only the answer and the
PNG pictures itself, so give it the same folder as ``out_dir``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.io.notes import note
from learch_torch.tasks.base import query_int_pair
from learch_torch.tasks.navigation.geo import GeoImage, cells_to_xy, write_costmap_tif, write_path_geojson
from learch_torch.tasks.navigation.geo_paths import parse_crs, xy_to_cells


def _xy(value: Any, name: str) -> np.ndarray:
    v = value.tolist() if isinstance(value, np.ndarray) else value
    ok = isinstance(v, (list, tuple)) and len(v) == 2
    if not ok or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ValueError(f"{name} must be [x,y] with two numbers (world coordinates), got {v!r}")
    return np.asarray([v], np.float64)


def query_cell(query: Mapping[str, Any], name: str, geo: GeoImage) -> tuple[int, int]:
    """The ``name`` (``start`` or ``goal``) cell of a query: ``NAME=[r,c]`` or ``NAME_xy=[x,y]`` (in ``crs``,
    default the raster's); a point outside the raster is a one-line ValueError."""
    cell, xy = query.get(name), query.get(f"{name}_xy")
    if (cell is None) == (xy is None):
        what = "both" if cell is not None else "neither"
        raise ValueError(f"give {name}=[r,c] or {name}_xy=[x,y] (got {what})")
    if cell is not None:
        return query_int_pair(cell, name)
    crs = parse_crs(query["crs"], "crs") if query.get("crs") is not None else geo.crs
    point = _xy(xy, f"{name}_xy")
    rc = np.floor(xy_to_cells(point, crs, geo.crs, geo.transform))[0]
    h, w = geo.image.shape[:2]
    if not (np.isfinite(rc).all() and 0 <= rc[0] < h and 0 <= rc[1] < w):
        raise ValueError(
            f"{name}_xy={point[0].tolist()} (in {crs.to_string()}, the CRS of both start_xy and goal_xy) lies outside the "
            f"raster (bounds {[round(b, 3) for b in geo.bounds]} in {geo.crs.to_string()})"
        )
    return int(rc[0]), int(rc[1])


def write_geo_outputs(
    query: Mapping[str, Any], image_name: str, geo: GeoImage, res: dict[str, Any]
) -> dict[str, Any]:
    """The georeferenced part of the answer (the path's world coordinates and CRS) and, with ``geo_out``, the
    cost map GeoTIFF and the path GeoJSON written there (their names in the answer)."""
    path = np.asarray(res["path"])
    extra: dict[str, Any] = {"crs": geo.crs.to_string(), "path_xy": cells_to_xy(path, geo.transform).tolist()}
    out = query.get("geo_out")
    if out is None:
        note("give geo_out=DIR (e.g. the out_dir) to write the cost map as a GeoTIFF and the path as GeoJSON")
        return extra
    folder = Path(str(out))
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"geo_out={folder} is an existing file; give a folder")
    folder.mkdir(parents=True, exist_ok=True)
    stem = Path(image_name).stem
    tif = write_costmap_tif(folder / f"{stem}_costmap.tif", res["costs"], geo)
    gj = write_path_geojson(folder / f"{stem}_path.geojson", path, geo, float(res["cost"]))
    extra["files"] = [str(tif), str(gj)]
    return extra
