"""Taxi data: generation (network, hidden world, trips split into train / val / test) and the folder format.

Folder format::

    ROOT/network.json            RoadNetwork.to_dict(): xy, indptr, head, length, speed, category, lanes, road;
                                 optional "directions": (E, 2, 2) unit directions of each segment at its start
                                 and end along its street (written by learch-make-data taxi --from-osm)
    ROOT/{train,val,test}.json   {"trips": [{"driver": d, "nodes": [v0, v1, ..., destination]}, ...]}
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from learch_torch.core.splits import SPLITS as SPLITS  # re-export: the name's old home
from learch_torch.iohc.graph_models import check_trip
from learch_torch.tasks.base import GeneratedSplits
from learch_torch.tasks.common.files import read_json
from learch_torch.tasks.taxi.drivers import DriverConfig, World, make_world, simulate_trips
from learch_torch.tasks.taxi.network import CATEGORIES, RoadNetwork, generate_network


@dataclass
class TaxiData:
    """A road network with trips per split (``(driver, nodes)``), when generated the hidden world, and where the
    streets have a geometry (OSM) the (E, 2, 2) unit directions of each segment at its start and end (the turn
    angles of ``task.turn_features``; None: the straight line between its intersections)."""

    network: RoadNetwork
    trips: dict[str, list[tuple[int, np.ndarray]]]
    world: World | None = None
    directions: np.ndarray | None = None


@dataclass(frozen=True)
class GeneratedTaxi(GeneratedSplits):
    """Settings of a generated data set (one network and driver population per seed).

    Args:
        seed: data seed.
        rows, cols: intersections of the grid city.
        num_train, num_val, num_test: trips per split.
        drivers: :class:`~learch_torch.tasks.taxi.drivers.DriverConfig` overrides.
    """

    seed: int = 0
    rows: int = 9
    cols: int = 9
    num_train: int = 250
    num_val: int = 100
    num_test: int = 250
    drivers: dict = field(default_factory=dict)


def generate(cfg: GeneratedTaxi) -> TaxiData:
    rng = np.random.default_rng([cfg.seed, 95])
    net = generate_network(rng, cfg.rows, cfg.cols)
    dcfg = DriverConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in cfg.drivers.items()})
    world = make_world(net, dcfg, rng)
    trips = simulate_trips(net, world, dcfg, cfg.num_train + cfg.num_val + cfg.num_test, rng)
    return TaxiData(net, cfg.in_order(trips), world)


def write(data: TaxiData, root: str | Path) -> Path:
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    doc = data.network.to_dict()
    if data.directions is not None:
        doc["directions"] = np.asarray(data.directions).tolist()
    (root / "network.json").write_text(json.dumps(doc))
    for s, trips in data.trips.items():
        recs = [{"driver": int(d), "nodes": n.tolist()} for d, n in trips]
        (root / f"{s}.json").write_text(json.dumps({"trips": recs}))
    return root


def read_network(root: str | Path) -> RoadNetwork:
    path = Path(root) / "network.json"
    doc = read_json(path, f"{path} does not exist (a taxi data folder has network.json and SPLIT.json)")
    try:
        net = RoadNetwork.from_dict(doc)
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: not a road network ({err})") from err
    check_network(net, path)
    return net


def read_directions(root: str | Path, net: RoadNetwork) -> np.ndarray | None:
    """The optional (E, 2, 2) segment end directions of ``ROOT/network.json`` (None: not saved; the turn angles
    are then the straight lines between intersections)."""
    path = Path(root) / "network.json"
    doc = read_json(path, f"{path} does not exist (a taxi data folder has network.json and SPLIT.json)")
    if "directions" not in doc:
        return None
    d = np.asarray(doc["directions"], dtype=np.float64)
    if d.shape != (net.num_edges, 2, 2) or not np.isfinite(d).all():
        raise ValueError(
            f"{path}: directions must be finite [[dx, dy], [dx, dy]] pairs, one per segment ({net.num_edges})"
        )
    return d


def check_network(net: RoadNetwork, path: str | Path) -> None:
    """One-line ``ValueError`` naming ``path`` and the field unless the network's arrays agree: ``indptr`` runs
    from 0 to E non-decreasing, heads are intersections, categories index ``CATEGORIES``, lanes >= 1, speeds
    > 0 and lengths >= 0 (the cost features must be >= 0), all finite."""
    n, E = net.num_nodes, net.num_edges
    if net.xy.ndim != 2 or net.xy.shape[1] != 2 or not np.isfinite(net.xy).all():
        raise ValueError(f"{path}: xy must be finite [x, y] pairs, one per intersection")
    ptr = net.indptr
    if ptr.shape != (n + 1,) or ptr[0] != 0 or ptr[-1] != E or (np.diff(ptr) < 0).any():
        raise ValueError(
            f"{path}: indptr must be {n + 1} non-decreasing offsets from 0 to {E} (the segments)"
        )
    for key in ("length", "speed", "category", "lanes", "road"):
        if getattr(net, key).shape != (E,):
            raise ValueError(f"{path}: {key} must have one entry per segment ({E}, as head)")
    checks = (
        ("head", (net.head >= 0) & (net.head < n), f"an intersection in [0, {n})"),
        ("category", (net.category >= 0) & (net.category < len(CATEGORIES)), f"in [0, {len(CATEGORIES)})"),
        ("lanes", net.lanes >= 1, ">= 1"),
        ("speed", np.isfinite(net.speed) & (net.speed > 0), "a finite number > 0 (km/h)"),
        ("length", np.isfinite(net.length) & (net.length >= 0), "a finite number >= 0 (km)"),
        ("road", net.road >= 0, ">= 0"),
    )
    for key, ok, what in checks:
        if not ok.all():
            k = int(np.argmin(ok))
            raise ValueError(f"{path}: {key}[{k}] = {getattr(net, key)[k]} must be {what}; fix that segment")


def read_split(root: str | Path, split: str, network: RoadNetwork) -> list[tuple[int, np.ndarray]]:
    path = Path(root) / f"{split}.json"
    doc = read_json(path, f"{path} does not exist")
    if not isinstance(doc, dict) or not isinstance(doc.get("trips"), list):
        raise ValueError(f'{path}: expected {{"trips": [{{"driver": d, "nodes": [...]}}, ...]}}')
    out = []
    for i, t in enumerate(doc["trips"]):
        driver = t.get("driver", 0) if isinstance(t, dict) else None
        if not isinstance(driver, int) or isinstance(driver, bool) or "nodes" not in t:
            raise ValueError(
                f'{path}: trip {i} must be {{"driver": d, "nodes": [v0, ..., destination]}} (driver an integer), '
                f"got {str(t)[:60]}"
            )
        nodes = check_trip(network.graph, np.asarray(t["nodes"]), f"{path}: trip {i}")
        out.append((driver, nodes))
    return out


class TaxiFolder:
    """The task's data format (``DataFormat``): records are ``{"driver", "nodes"}`` dicts per trip."""

    def read_split(self, root: str | Path, split: str) -> list[dict]:
        net = read_network(root)
        return [{"driver": d, "nodes": n.tolist()} for d, n in read_split(root, split, net)]

    def write_split(self, root: str | Path, split: str, records: Sequence[dict]) -> Path:
        root = Path(root)
        root.mkdir(parents=True, exist_ok=True)
        (root / f"{split}.json").write_text(json.dumps({"trips": list(records)}))
        return root
