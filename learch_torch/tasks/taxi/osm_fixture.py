"""A small bring-your-own driver data set: an OpenStreetMap file of a few blocks and GPS traces over it, to try
``task=taxi task.data.format=osm`` (docs/your_data.md).

    python -m learch_torch.tasks.taxi.osm_fixture OUT

writes ``OUT/network.osm`` (OSM XML: a 5 x 6 grid of blocks of about 120 m near 48.14 N 11.57 E; one primary
avenue with ``maxspeed=50`` and 4 lanes, two secondary streets, residential streets with ``maxspeed=30`` on
some, one one-way street, one curved street with a shape node), and per split a folder of traces of simulated
drivers (``learch_torch.tasks.taxi.drivers``) driving it, sampled every 10 m with 4 m of GPS noise:
``OUT/train/traces.csv`` (columns time, lat, lon, driver, trip) and ``OUT/val/*.gpx``, ``OUT/test/*.gpx``, plus
``OUT/test/lost.gpx``, a trace 2 km away from every street (the reader drops it with a note).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

ROWS, COLS = 5, 6
LAT0, LON0 = 48.14, 11.57
STEP_LAT, STEP_LON = 0.00108, 0.00162  # about 120 m each way
TRIPS = {"train": 40, "val": 10, "test": 12}


def _way(wid: int, refs: list[int], tags: dict[str, str]) -> str:
    nds = "".join(f'<nd ref="{r}"/>' for r in refs)
    tg = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
    return f'<way id="{wid}">{nds}{tg}</way>'


def osm_xml() -> str:
    """The OSM XML of the grid (see the module docstring)."""
    nid = {(i, j): 1 + i * COLS + j for i in range(ROWS) for j in range(COLS)}
    nodes = [
        f'<node id="{n}" lat="{LAT0 + i * STEP_LAT:.7f}" lon="{LON0 + j * STEP_LON:.7f}"/>'
        for (i, j), n in nid.items()
    ]
    shape = 1000  # a shape node bending the street between (3, 1) and (3, 2)
    nodes.append(f'<node id="{shape}" lat="{LAT0 + 3.3 * STEP_LAT:.7f}" lon="{LON0 + 1.5 * STEP_LON:.7f}"/>')
    ways, wid = [], 100
    for i in range(ROWS):  # east-west streets, one per row of blocks, split at each intersection
        for j in range(COLS - 1):
            tags = (
                {"highway": "primary", "maxspeed": "50", "lanes": "4"}
                if i == 2
                else {"highway": "residential"}
            )
            if i in (0, 4) and j % 2 == 0:
                tags["maxspeed"] = "30"
            if i == 1 and j == 3:
                tags["oneway"] = "yes"
            refs = (
                [nid[(i, j)], shape, nid[(i, j + 1)]] if (i, j) == (3, 1) else [nid[(i, j)], nid[(i, j + 1)]]
            )
            ways.append(_way(wid, refs, tags))
            wid += 1
    for j in range(COLS):  # north-south streets
        for i in range(ROWS - 1):
            tags = (
                {"highway": "secondary", "maxspeed": "30 mph"} if j in (1, 4) else {"highway": "residential"}
            )
            ways.append(_way(wid, [nid[(i, j)], nid[(i + 1, j)]], tags))
            wid += 1
    body = "".join(nodes + ways)
    return f"<?xml version='1.0' encoding='UTF-8'?><osm version='0.6' generator='learch-torch'>{body}</osm>"


EARTH = 6371008.8  # m, mean radius: the traces are drawn in a local tangent plane, not through the reader


def grid_cells(osm: Any) -> np.ndarray:
    """(n, 2) the grid position (row i, column j) of every intersection of the network read from the file."""
    from learch_torch.tasks.taxi.osm import need_osmnx

    _, pyproj = need_osmnx()
    back = pyproj.Transformer.from_crs(osm.crs, "EPSG:4326", always_xy=True)
    lon, lat = back.transform(*(osm.network.xy * 1000.0 + osm.origin).T)
    return np.column_stack([np.rint((lat - LAT0) / STEP_LAT), np.rint((lon - LON0) / STEP_LON)]).astype(int)


def drive_lonlat(cells: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """(K, 2) lat, lon of the streets a trip drives, from the map's own definition (grid points, the shape node of
    the curved street, the corners the simplified graph joins through): independent of the reader's geometry."""
    pts = [cells[nodes[0]].astype(float)]
    for u, v in zip(nodes[:-1], nodes[1:], strict=True):
        a, b = cells[u], cells[v]
        if {tuple(a), tuple(b)} == {(3, 1), (3, 2)}:
            pts.append(np.array([3.3, 1.5]))
        elif abs(a - b).sum() == 2:  # through a corner of the grid (simplified away)
            pts.append(
                np.array(
                    [a[0] if a[0] in (0, ROWS - 1) else b[0], a[1] if a[1] in (0, COLS - 1) else b[1]], float
                )
            )
        pts.append(b.astype(float))
    ij = np.asarray(pts)
    return np.column_stack([LAT0 + ij[:, 0] * STEP_LAT, LON0 + ij[:, 1] * STEP_LON])


def sample_fixes(latlon: np.ndarray, spacing: float, noise: float, rng: np.random.Generator) -> np.ndarray:
    """(T, 2) lat, lon every ``spacing`` metres along a polyline, with Gaussian noise of ``noise`` metres."""
    k = np.cos(np.radians(LAT0)) * EARTH
    xy = np.column_stack([np.radians(latlon[:, 1] - LON0) * k, np.radians(latlon[:, 0] - LAT0) * EARTH])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    at = np.arange(0.0, s[-1], spacing)
    fixes = np.column_stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])])
    fixes += rng.normal(0.0, noise, fixes.shape)
    return np.column_stack([LAT0 + np.degrees(fixes[:, 1] / EARTH), LON0 + np.degrees(fixes[:, 0] / k)])


def _gpx(tracks: list[tuple[int, np.ndarray, np.ndarray]]) -> str:
    body = []
    for driver, lat, lon in tracks:
        pts = "".join(
            f'<trkpt lat="{a:.7f}" lon="{b:.7f}"><time>2026-05-01T08:{k // 60:02d}:{k % 60:02d}Z</time></trkpt>'
            for k, (a, b) in enumerate(zip(lat, lon, strict=True))
        )
        body.append(f"<trk><type>{driver}</type><trkseg>{pts}</trkseg></trk>")
    return f'<?xml version="1.0"?><gpx version="1.1" creator="learch-torch" xmlns="http://www.topografix.com/GPX/1/1">{"".join(body)}</gpx>'


def write_fixture(out: str | Path, seed: int = 0, left_turn: float = 0.0) -> Path:
    """Write the data set (see the module docstring) under ``out``; ``left_turn``: the drivers' extra cost of a
    left turn (:class:`~learch_torch.tasks.taxi.drivers.DriverConfig`; 0: the shipped fixture)."""
    from learch_torch.tasks.taxi.drivers import DriverConfig, make_world, simulate_trips
    from learch_torch.tasks.taxi.osm import read_osm_network

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "network.osm").write_text(osm_xml())
    osm = read_osm_network(out / "network.osm")
    rng = np.random.default_rng([seed, 71])
    cfg = DriverConfig(drivers=4, min_hops=3, left_turn=left_turn)
    world = make_world(osm.network, cfg, rng)
    cells = grid_cells(osm)
    for split, count in TRIPS.items():
        folder = out / split
        folder.mkdir(exist_ok=True)
        rows, tracks = ["time,lat,lon,driver,trip"], []
        for t, (driver, nodes) in enumerate(simulate_trips(osm.network, world, cfg, count, rng)):
            fixes = sample_fixes(drive_lonlat(cells, nodes), 10.0, 4.0, rng)
            lat, lon = fixes[:, 0], fixes[:, 1]
            rows += [
                f"{k * 2},{a:.7f},{b:.7f},{driver},{t}" for k, (a, b) in enumerate(zip(lat, lon, strict=True))
            ]
            tracks.append((driver, lat, lon))
        if split == "train":
            (folder / "traces.csv").write_text("\n".join(rows) + "\n")
        else:
            for k in range(0, len(tracks), 4):
                (folder / f"drive_{k // 4:02d}.gpx").write_text(_gpx(tracks[k : k + 4]))
    lat = np.full(20, LAT0 - 0.02) + rng.normal(0, 1e-5, 20)
    (out / "test" / "lost.gpx").write_text(_gpx([(0, lat, np.linspace(LON0, LON0 + 0.002, 20))]))
    return out


if __name__ == "__main__":  # pragma: no cover - a documented command
    if len(sys.argv) != 2:
        sys.exit("usage: python -m learch_torch.tasks.taxi.osm_fixture OUT")
    print(f"wrote {write_fixture(sys.argv[1])}")
