"""Demonstrations recorded as GPS tracks: GeoJSON LineStrings or GPX tracks in any CRS, turned into the
8-connected [row, col] cell paths of a raster.

Each point is reprojected (pyproj) to the raster's CRS, then through the inverse of the raster's affine
transform to a cell (the cell whose area holds it). Points outside the raster are clipped (a track that leaves
and re-enters becomes two paths), a point in the same cell as the one before is dropped, and the cells between
consecutive points are filled with a straight line (each step to an 8-neighbour), so a track sampled more
sparsely than the grid still gives a path through every cell it crosses. What was clipped, dropped or filled is
said in one ``note:`` per file.
"""

from __future__ import annotations

import importlib
import json
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learch_torch.io.notes import note

INSTALL_HINT = "geo-referenced navigation data needs rasterio and pyproj: pip install -e '.[geo]'"


def geo_module(name: str) -> Any:
    """The optional module ``name`` (``rasterio``, ``rasterio.warp``, ``pyproj``, ...), or a one-line ValueError
    naming the ``geo`` extra when it is not installed."""
    try:
        return importlib.import_module(name)
    except ImportError:
        raise ValueError(INSTALL_HINT) from None


TRACK_SUFFIXES = (".geojson", ".gpx")
WGS84 = "EPSG:4326"


@dataclass(frozen=True)
class Track:
    """One recorded line: (N, 2) float64 ``xy`` (x = easting or longitude) in ``crs``."""

    xy: np.ndarray
    crs: str


def parse_crs(value: Any, where: str) -> Any:
    """A ``pyproj.CRS`` from a user's CRS (``EPSG:32632``, a WKT or PROJ string), or a one-line ValueError."""
    CRS = geo_module("pyproj").CRS
    CRSError = geo_module("pyproj.exceptions").CRSError

    try:
        return CRS.from_user_input(value)
    except (CRSError, TypeError, ValueError):
        raise ValueError(
            f"{where}: CRS {value!r} is not understood; give e.g. EPSG:4326 (lon/lat) or EPSG:32632 (UTM 32N)"
        ) from None


def _gpx_tracks(path: Path) -> list[Track]:
    """The track segments (``trkseg``) and routes (``rte``) of a GPX file, in WGS84."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not a readable GPX (XML) file ({exc})") from None
    tracks = []
    for el in root.iter():
        tag = el.tag.rsplit("}", 1)[-1]
        point_tag = {"trkseg": "trkpt", "rte": "rtept"}.get(tag)
        if point_tag is None:
            continue
        pts = [p for p in el if p.tag.rsplit("}", 1)[-1] == point_tag]
        try:
            xy = [(float(p.attrib["lon"]), float(p.attrib["lat"])) for p in pts]
        except (KeyError, ValueError):
            raise ValueError(f"{path}: a {point_tag} lacks a numeric lat or lon attribute") from None
        if xy:
            tracks.append(Track(np.asarray(xy, np.float64).reshape(-1, 2), WGS84))
    return tracks


def _lines(geometry: Any) -> list[Any]:
    if not isinstance(geometry, dict):
        return []
    kind = geometry.get("type")
    if kind == "LineString":
        return [geometry.get("coordinates")]
    if kind == "MultiLineString":
        return list(geometry.get("coordinates") or [])
    if kind == "GeometryCollection":
        return [c for g in geometry.get("geometries") or [] for c in _lines(g)]
    return []


def _geojson_tracks(path: Path, default_crs: str | None) -> list[Track]:
    """The LineStrings of a GeoJSON file; its CRS is its legacy ``crs`` member, else ``default_crs``, else WGS84
    (RFC 7946)."""
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a GeoJSON object (FeatureCollection, Feature or LineString)")
    named = (
        ((doc.get("crs") or {}).get("properties") or {}).get("name")
        if isinstance(doc.get("crs"), dict)
        else None
    )
    crs = named or default_crs or WGS84
    features = doc.get("features") if doc.get("type") == "FeatureCollection" else [doc]
    geoms = [
        f.get("geometry") if isinstance(f, dict) and f.get("type") == "Feature" else f for f in features or []
    ]
    tracks = []
    for line in (c for g in geoms for c in _lines(g)):
        try:
            xy = np.asarray([p[:2] for p in line], np.float64).reshape(-1, 2)
        except (TypeError, ValueError):
            raise ValueError(f"{path}: a LineString's coordinates are not [x, y] number pairs") from None
        tracks.append(Track(xy, str(crs)))
    return tracks


def read_tracks(path: str | Path, default_crs: str | None = None) -> list[Track]:
    """The tracks of a ``.gpx`` or ``.geojson`` file (at least one, each with its CRS).

    Args:
        default_crs: the CRS of a GeoJSON without a ``crs`` member (None: WGS84 lon/lat, as RFC 7946 says).
    """
    path = Path(path)
    tracks = _gpx_tracks(path) if path.suffix.lower() == ".gpx" else _geojson_tracks(path, default_crs)
    if not tracks:
        what = "trk/trkseg/trkpt or rte/rtept" if path.suffix.lower() == ".gpx" else "LineString geometries"
        raise ValueError(f"{path} holds no tracks; expected {what}")
    for t in tracks:
        crs = parse_crs(t.crs, str(path))
        if crs.is_geographic and (np.abs(t.xy[:, 0]).max() > 180 or np.abs(t.xy[:, 1]).max() > 90):
            raise ValueError(
                f"{path}: coordinates such as {t.xy[0].tolist()} are not lon/lat in {t.crs}; the track looks "
                "projected: name its CRS (a GeoJSON crs member, or task.data.geo.track_crs=EPSG:...)"
            )
    return tracks


def xy_to_cells(xy: np.ndarray, crs: Any, raster_crs: Any, transform: Any) -> np.ndarray:
    """(N, 2) float64 fractional [row, col] of points ``xy`` in ``crs`` on a raster (its CRS, affine transform);
    cell (r, c) covers [r, r + 1) x [c, c + 1)."""
    Transformer = geo_module("pyproj").Transformer

    tr = Transformer.from_crs(crs, raster_crs, always_xy=True)
    x, y = (np.asarray(v, np.float64) for v in tr.transform(xy[:, 0], xy[:, 1]))
    inv = ~transform
    with np.errstate(invalid="ignore"):  # a point pyproj cannot transform is inf: no cell, clipped
        col = inv.a * x + inv.b * y + inv.c
        row = inv.d * x + inv.e * y + inv.f
    return np.stack([row, col], axis=1)


def line_cells(cells: np.ndarray) -> np.ndarray:
    """The 8-connected path through consecutive distinct cells (M, 2): a straight (Bresenham-like) line between
    each pair, every step one cell along the longer axis."""
    if len(cells) < 2:
        return cells
    d = np.diff(cells, axis=0)
    n = np.abs(d).max(axis=1)
    idx = np.repeat(np.arange(len(d)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    steps = np.floor(k[:, None] * d[idx] / n[idx, None] + 0.5).astype(np.int64)
    return np.concatenate([cells[idx] + steps, cells[-1:]])


@dataclass
class Rasterised:
    """Cell paths of a file's tracks and what was done to get them (``counts`` keyed as :data:`_DONE`)."""

    paths: list[np.ndarray]
    points: int = 0
    counts: Counter[str] = field(default_factory=Counter)

    def summary(self) -> str:
        parts = [f"{len(self.paths)} paths from {self.points} points"]
        parts += [f"{self.counts[k]} {what}" for k, what in _DONE.items() if self.counts[k]]
        return "; ".join(parts)


_DONE = {
    "clipped": "points outside the raster clipped",
    "deduplicated": "points in the cell of the point before dropped",
    "filled": "cells filled in between points further apart than a cell",
    "dropped": "pieces shorter than two cells dropped",
}


def rasterise(tracks: list[Track], raster_crs: Any, transform: Any, shape: tuple[int, int]) -> Rasterised:
    """The 8-connected cell paths of ``tracks`` on a raster of ``shape`` (rows, cols)."""
    out = Rasterised([])
    for t in tracks:
        rc = np.floor(xy_to_cells(t.xy, t.crs, raster_crs, transform))
        ok = np.isfinite(rc).all(axis=1)
        rc = np.where(ok[:, None], rc, -1).astype(np.int64)
        inside = ok & (rc[:, 0] >= 0) & (rc[:, 0] < shape[0]) & (rc[:, 1] >= 0) & (rc[:, 1] < shape[1])
        out.points += len(rc)
        out.counts["clipped"] += int((~inside).sum())
        runs = np.split(np.arange(len(rc)), np.flatnonzero(np.diff(inside.astype(np.int8))) + 1)
        for run in runs:
            if not inside[run[0]]:
                continue
            cells = rc[run]
            keep = np.concatenate([[True], np.any(np.diff(cells, axis=0) != 0, axis=1)])
            out.counts["deduplicated"] += int((~keep).sum())
            cells = cells[keep]
            if len(cells) < 2:
                out.counts["dropped"] += 1
                continue
            path = line_cells(cells)
            out.counts["filled"] += len(path) - len(cells)
            out.paths.append(path)
    return out


def track_paths(
    path: Path, raster_crs: Any, transform: Any, shape: tuple[int, int], bounds: Any, default_crs: str | None
) -> list[np.ndarray]:
    """The cell paths of one demonstrations file on its raster, with a note of what was done; a file none of
    whose tracks crosses the raster is a one-line ValueError giving the raster's bounds."""
    res = rasterise(read_tracks(path, default_crs), raster_crs, transform, shape)
    if not res.paths:
        raise ValueError(
            f"{path}: no track crosses the raster ({res.counts['clipped']} of {res.points} points outside its bounds "
            f"{[round(b, 3) for b in bounds]} in {raster_crs.to_string()}); check the track's CRS and that it "
            "belongs to this raster"
        )
    note(f"{path}: {res.summary()}")
    return res.paths
