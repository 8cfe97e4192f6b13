"""``task.data.format=osm``: a taxi data set from an OpenStreetMap (or GraphML) file and GPS traces.

Folder layout::

    ROOT/network.osm | network.osm.xml | network.graphml   the road network (osmnx reads it; no download)
    ROOT/{train,val,test}/*.gpx | *.csv                    GPS traces (learch_torch.tasks.taxi.traces)

Every trace is map-matched onto the network (:mod:`learch_torch.tasks.taxi.map_matching`) into trips (node
sequences ending at their destination), which the taxi models train on as on the folder format. What the
matcher leaves out (fixes far from any street, traces matching no street, traces split where no drive joins
consecutive fixes) is said in one note per split.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from learch_torch.core.splits import SPLITS
from learch_torch.io.notes import note
from learch_torch.tasks.taxi.map_matching import Matcher, MatchSettings
from learch_torch.tasks.taxi.osm import OsmNetwork, read_osm_network
from learch_torch.tasks.taxi.traces import read_traces
from learch_torch.tasks.taxi.turns import segment_directions

NETWORK_NAMES = ("network.osm", "network.osm.xml", "network.graphml")


def network_file(root: str | Path) -> Path:
    """The road network file of an osm data folder, or a one-line error naming the names looked for."""
    root = Path(root)
    for name in NETWORK_NAMES:
        if (root / name).is_file():
            return root / name
    raise FileNotFoundError(
        f"{root} has no {', '.join(NETWORK_NAMES[:-1])} or {NETWORK_NAMES[-1]} (task.data.format=osm)"
    )


def _names(sources: list[str]) -> str:
    return ", ".join(sources[:3]) + (" ..." if len(sources) > 3 else "")


def match_split(matcher: Matcher, folder: Path) -> list[tuple[int, np.ndarray]]:
    """The trips ``(driver, nodes)`` of every trace in ``folder``, with one note of what was left out."""
    trips: list[tuple[int, np.ndarray]] = []
    lost: list[str] = []
    parked: list[str] = []
    unmatched = splits = thinned = short = 0
    traces = read_traces(folder)
    for trace in traces:
        result = matcher.match(trace)
        if not result.trips:
            (parked if result.short else lost).append(trace.source)
        trips += [(trace.driver, nodes) for nodes in result.trips]
        unmatched, splits = unmatched + result.unmatched, splits + result.splits
        thinned, short = thinned + result.thinned, short + result.short
    if not trips and len(parked) == len(traces):
        raise ValueError(
            f"{folder}: none of its {len(traces)} traces leaves the street it starts on: no turn to learn from"
        )
    if not trips:
        raise ValueError(
            f"{folder}: none of its {len(traces)} traces matches a street of the network within "
            f"task.data.matching.radius={matcher.settings.radius} m (wrong area, or lat/lon swapped?)"
        )
    radius = matcher.settings.radius
    said = (
        (lost, f"{len(lost)} matched no street and were dropped ({_names(lost)})"),
        (unmatched, f"{unmatched} fixes farther than {radius} m from every street dropped"),
        (splits, f"{splits} splits where no drive joins consecutive fixes"),
        (parked, f"{len(parked)} never left the street they started on and were dropped ({_names(parked)})"),
        (short, f"{short} pieces that never left one street dropped"),
        (thinned, f"{thinned} fixes within 2 sigma of the previous one thinned"),
    )
    parts = [
        f"{folder}: {len(traces)} traces -> {len(trips)} trips",
        *(text for count, text in said if count),
    ]
    note("; ".join(parts))
    return trips


def read_osm_folder(
    root: str | Path, settings: MatchSettings | None = None
) -> tuple[OsmNetwork, dict[str, list[tuple[int, np.ndarray]]]]:
    """The network and the matched trips of each split folder present under ``root``."""
    root = Path(root)
    osm = read_osm_network(network_file(root))
    if osm.notes:
        note(f"{network_file(root)}: " + "; ".join(f"{n} {what}" for what, n in osm.notes.items()))
    matcher = Matcher(osm, settings)
    splits = {s: match_split(matcher, root / s) for s in SPLITS if (root / s).is_dir()}
    if "train" not in splits:
        raise FileNotFoundError(f"{root} has no train/ folder of GPS traces (task.data.format=osm)")
    return osm, splits


def osm_directions(osm: OsmNetwork) -> np.ndarray:
    """(E, 2, 2) unit directions of every segment at its start and end along its street geometry (a curved
    street turns by its last piece, not its chord: the turn angles of ``task.turn_features``)."""
    net = osm.network
    pieces = (osm.piece_start, osm.piece_end, osm.piece_edge, osm.piece_offset)
    return segment_directions(net.xy, net.tail, net.head, pieces)
