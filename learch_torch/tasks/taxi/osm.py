"""A road network from an OpenStreetMap file or a GraphML file on disk (osmnx; nothing is downloaded).

:func:`read_osm_network` turns the public streets for cars of ``.osm`` / ``.osm.xml`` (OSM XML) or ``.graphml``
(osmnx's own format) into the taxi task's :class:`~learch_torch.tasks.taxi.network.RoadNetwork`: the ways osmnx's
``drive`` filter keeps (:func:`drivable`: no footways, cycleways, service roads, railways or buildings, nothing
private), osmnx's simplified graph of them (one node per intersection or dead end), projected to its UTM zone
(whatever CRS a GraphML was saved in), its largest strongly connected part, one directed segment per street
direction. Per-segment features come from the OSM tags:

- ``category``: ``highway`` motorway / trunk / primary (and their ``_link``) -> highway; secondary / tertiary ->
  arterial; every other drivable class -> residential;
- ``speed``: ``maxspeed`` in km/h (``mph`` converted); missing or unreadable -> the category's 30 / 50 / 80;
- ``lanes``: per direction: ``lanes`` of a one-way street, half of a two-way street's (rounded up); missing ->
  the category's 1 / 2 / 3;
- ``length``: osmnx's edge length (along the street's geometry), in km.

What is dropped (self-loops, the shorter duplicate of parallel edges, nodes outside the largest strongly
connected part) is counted in :attr:`OsmNetwork.notes`. The street geometry stays, in metres, for map matching
(:mod:`learch_torch.tasks.taxi.map_matching`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from learch_torch.tasks.taxi.network import RoadNetwork

OSM_SUFFIXES = (".osm", ".xml", ".graphml")
HIGHWAY_CLASSES = {"motorway": 2, "trunk": 2, "primary": 2, "secondary": 1, "tertiary": 1}
DEFAULT_SPEED = (30.0, 50.0, 80.0)  # km/h per category (residential, arterial, highway)
DEFAULT_LANES = (1, 2, 3)
MPH = 1.609344


INSTALL_HINT = "OpenStreetMap and GraphML road networks need osmnx (and pyproj): pip install -e '.[osm]'"


def need_osmnx() -> tuple[Any, Any]:
    """The osmnx and pyproj modules, or a one-line ValueError naming the extra that installs them."""
    try:
        import osmnx
        import pyproj
    except ImportError:
        raise ValueError(INSTALL_HINT) from None
    return osmnx, pyproj


@dataclass(frozen=True)
class OsmNetwork:
    """A road network read from OSM, with what map matching needs.

    Attributes:
        network: the task's road network (xy in km from ``origin``, lengths in km).
        crs: the projected CRS of the coordinates (osmnx's UTM zone), as a string pyproj reads.
        origin: (2,) metres in ``crs`` subtracted from every position (the network's south-west corner).
        piece_start, piece_end: (P, 2) metres (from ``origin``) of the straight pieces of every segment's geometry.
        piece_edge: (P,) int64 segment of each piece.
        piece_offset: (P,) metres along its segment where the piece starts.
        notes: what was dropped or converted, by kind (counts).

    Map matching measures along the pieces: :attr:`length_m` is each segment's geometry length in ``crs``.
    """

    network: RoadNetwork
    crs: str
    origin: np.ndarray
    piece_start: np.ndarray
    piece_end: np.ndarray
    piece_edge: np.ndarray
    piece_offset: np.ndarray
    notes: dict[str, int]

    @property
    def length_m(self) -> np.ndarray:
        """(E,) metres along each segment's geometry (the sum of its pieces)."""
        piece = np.linalg.norm(self.piece_end - self.piece_start, axis=1)
        return np.bincount(self.piece_edge, weights=piece, minlength=self.network.num_edges)


def _first(value: Any) -> Any:
    return value[0] if isinstance(value, list) and value else value


def road_category(highway: Any) -> int:
    """Category index of an OSM ``highway`` value (a list takes its first entry; ``_link`` counts as its road)."""
    name = str(_first(highway) or "").removesuffix("_link")
    return HIGHWAY_CLASSES.get(name, 0)


def speed_kmh(maxspeed: Any, category: int) -> tuple[float, bool]:
    """(km/h, whether the tag was read) of an OSM ``maxspeed`` value; the category's default otherwise."""
    m = re.match(r"\s*(\d+(?:\.\d+)?)\s*(mph)?", str(_first(maxspeed) or "").lower())
    if m and float(m.group(1)) > 0:
        return float(m.group(1)) * (MPH if m.group(2) else 1.0), True
    return DEFAULT_SPEED[category], False


def lanes_per_direction(lanes: Any, oneway: bool, category: int) -> int:
    """Lanes of one direction from an OSM ``lanes`` value (a two-way street's count is split between both)."""
    m = re.match(r"\s*(\d+)", str(_first(lanes) or ""))
    if not m or int(m.group(1)) < 1:
        return DEFAULT_LANES[category]
    total = int(m.group(1))
    return total if oneway else max(1, math.ceil(total / 2))


UNDRIVABLE = frozenset(
    "abandoned bridleway bus_guideway construction corridor cycleway elevator escalator footway no path "
    "pedestrian planned platform proposed raceway razed rest_area service services steps track".split()
)
"""``highway`` values that are not public streets for cars (osmnx's ``drive`` network filter)."""
NO_ACCESS = frozenset({"no", "private"})


def drivable(tags: dict[str, Any]) -> bool:
    """Whether an OSM way's tags make it a public street for cars (osmnx's ``drive`` filter): a ``highway`` not in
    :data:`UNDRIVABLE`, not an area, and no ``access`` / ``motor_vehicle`` / ``motorcar`` of no or private."""
    highway = _first(tags.get("highway"))
    if highway is None or str(highway) in UNDRIVABLE or str(_first(tags.get("area", ""))) == "yes":
        return False
    return not any(str(_first(tags.get(k, ""))) in NO_ACCESS for k in ("access", "motor_vehicle", "motorcar"))


def load_osm_graph(path: str | Path, notes: dict[str, int] | None = None) -> Any:
    """osmnx's MultiDiGraph of the public streets for cars in ``path`` (OSM XML or GraphML), simplified (one node
    per intersection or dead end) and projected to its UTM zone (metres). Ways that are not such streets
    (footways, railways, buildings, private roads) are dropped and counted in ``notes``."""
    ox, _ = need_osmnx()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (an OpenStreetMap .osm/.osm.xml or a .graphml file)")
    if path.suffix.lower() not in OSM_SUFFIXES:
        raise ValueError(f"{path}: a road network is a .osm, .osm.xml or .graphml file")
    tags = ox.settings.useful_tags_way
    ox.settings.useful_tags_way = list(
        dict.fromkeys([*tags, "highway", "area", "access", "motor_vehicle", "motorcar"])
    )
    try:
        if path.suffix.lower() == ".graphml":
            graph = ox.load_graphml(path)
        else:
            graph = ox.graph_from_xml(path, simplify=False, retain_all=True)
    except Exception as err:  # osmnx and its XML/GraphML parsers raise many kinds
        raise ValueError(
            f"{path}: osmnx cannot read this road network ({type(err).__name__}: {err})"
        ) from None
    finally:
        ox.settings.useful_tags_way = tags
    off = [(u, v, k) for u, v, k, d in graph.edges(keys=True, data=True) if not drivable(d)]
    if off and notes is not None:
        notes["edges of ways that are not public streets for cars dropped"] = len(off)
    graph.remove_edges_from(off)
    graph.remove_nodes_from([n for n in list(graph.nodes) if graph.degree(n) == 0])
    if graph.number_of_edges() == 0:
        raise ValueError(
            f"{path}: no public street for cars (an OSM way with a drivable highway tag) in this file"
        )
    if not graph.graph.get("simplified"):
        graph = ox.simplify_graph(graph)
    crs = graph.graph["crs"]
    if ox.projection.is_projected(crs):  # any projected CRS (feet, Web Mercator) back to lat/lon, then UTM
        graph = ox.project_graph(graph, to_latlong=True)
    return ox.project_graph(graph)


def _edge_rows(graph: Any, notes: dict[str, int]) -> dict[tuple[int, int], dict[str, Any]]:
    """One row per directed (u, v): the shortest of parallel edges; self-loops dropped."""
    rows: dict[tuple[int, int], dict[str, Any]] = {}
    for u, v, data in graph.edges(data=True):
        if u == v:
            notes["self-loops dropped"] = notes.get("self-loops dropped", 0) + 1
            continue
        if (u, v) in rows:
            notes["parallel edges dropped"] = notes.get("parallel edges dropped", 0) + 1
            if float(data.get("length", 0.0)) >= rows[(u, v)]["length"]:
                continue
        rows[(u, v)] = {**data, "length": float(data.get("length", 0.0))}
    return rows


def _strong_part(nodes: list[int], rows: dict[tuple[int, int], dict[str, Any]]) -> set[int]:
    """The nodes of the largest strongly connected part of the directed graph ``rows``."""
    index = {n: i for i, n in enumerate(nodes)}
    u = np.array([index[a] for a, _ in rows], dtype=np.int64)
    v = np.array([index[b] for _, b in rows], dtype=np.int64)
    m = csr_matrix((np.ones(len(u)), (u, v)), shape=(len(nodes), len(nodes)))
    _, label = connected_components(m, directed=True, connection="strong")
    keep = int(np.bincount(label).argmax())
    return {n for n, lab in zip(nodes, label.tolist(), strict=True) if lab == keep}


def _geometry(graph: Any, u: int, v: int, data: dict[str, Any]) -> np.ndarray:
    """(K, 2) metres along the street from node u to node v (the straight line where osmnx kept no geometry)."""
    geom = data.get("geometry")
    if geom is not None:
        pts = np.asarray(geom.coords, dtype=np.float64)[:, :2]
        a = np.array([graph.nodes[u]["x"], graph.nodes[u]["y"]])
        if np.linalg.norm(pts[0] - a) > np.linalg.norm(pts[-1] - a):
            pts = pts[::-1]
        return pts
    return np.array([[graph.nodes[n]["x"], graph.nodes[n]["y"]] for n in (u, v)], dtype=np.float64)


def read_osm_network(path: str | Path) -> OsmNetwork:
    """The road network of an OpenStreetMap or GraphML file (see the module docstring)."""
    notes: dict[str, int] = {}
    graph = load_osm_graph(path, notes)
    rows = _edge_rows(graph, notes)
    if not rows:
        raise ValueError(f"{path}: no street joins two different intersections")
    keep = _strong_part(sorted(graph.nodes), rows)
    dropped = graph.number_of_nodes() - len(keep)
    if dropped:
        notes["intersections outside the largest strongly connected part dropped"] = dropped
    rows = {k: r for k, r in rows.items() if k[0] in keep and k[1] in keep}
    if not rows:
        raise ValueError(f"{path}: no two intersections are joined both ways (every street is one-way out)")
    nodes = sorted(keep)
    index = {n: i for i, n in enumerate(nodes)}
    keys = sorted(rows, key=lambda k: (index[k[0]], index[k[1]]))
    xy_m = np.array([[graph.nodes[n]["x"], graph.nodes[n]["y"]] for n in nodes], dtype=np.float64)
    origin = xy_m.min(axis=0)
    tail = np.array([index[u] for u, _ in keys], dtype=np.int64)
    head = np.array([index[v] for _, v in keys], dtype=np.int64)
    cat, speed, lanes, length = [], [], [], []
    for u, v in keys:
        r = rows[(u, v)]
        c = road_category(r.get("highway"))
        kmh, read = speed_kmh(r.get("maxspeed"), c)
        if not read:
            notes["segments without a readable maxspeed (the category's speed used)"] = (
                notes.get("segments without a readable maxspeed (the category's speed used)", 0) + 1
            )
        oneway = str(_first(r.get("oneway", False))).lower() in ("true", "yes", "1")
        cat.append(c)
        speed.append(kmh)
        lanes.append(lanes_per_direction(r.get("lanes"), oneway, c))
        length.append(max(r["length"], 1e-3) / 1000.0)
    pair = np.sort(np.column_stack([tail, head]), axis=1)
    _, road = np.unique(pair, axis=0, return_inverse=True)
    net = RoadNetwork(
        xy=(xy_m - origin) / 1000.0,
        indptr=np.r_[0, np.cumsum(np.bincount(tail, minlength=len(nodes)))].astype(np.int64),
        head=head,
        length=np.asarray(length),
        speed=np.asarray(speed),
        category=np.asarray(cat, dtype=np.int64),
        lanes=np.asarray(lanes, dtype=np.int64),
        road=road.reshape(-1).astype(np.int64),
    )
    return OsmNetwork(net, str(graph.graph["crs"]), origin, *_pieces(graph, keys, rows, origin), notes)


def _pieces(
    graph: Any, keys: list[tuple[int, int]], rows: dict[tuple[int, int], dict[str, Any]], origin: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The straight pieces of every segment's geometry: starts, ends (P, 2), segment (P,), offset (P,)."""
    starts, ends, edges, offsets = [], [], [], []
    for e, (u, v) in enumerate(keys):
        pts = _geometry(graph, u, v, rows[(u, v)]) - origin
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        starts.append(pts[:-1])
        ends.append(pts[1:])
        edges.append(np.full(len(seg), e, dtype=np.int64))
        offsets.append(np.r_[0.0, np.cumsum(seg)[:-1]])
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(edges), np.concatenate(offsets)
