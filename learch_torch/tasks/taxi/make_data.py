"""Generate a taxi turn-prediction data set (road network, simulated drivers' trips) in the task's folder format.

    learch-make-data taxi --out DIR [--seed 0] [--rows 9 --cols 9] [--train 250 --val 100 --test 250]
    learch-make-data taxi --from-osm ROOT --out DIR

DIR gets network.json and {train,val,test}.json (see learch_torch/tasks/taxi/data.py); use it with
``learch-train task=taxi task.data.root=DIR``. With ``--from-osm ROOT`` the network and trips come from an
OpenStreetMap file and GPS traces (the ``task.data.format=osm`` folder, docs/your_data.md), map-matched once
(default matcher settings) and written in the folder format, so later runs read them without matching.
"""

from __future__ import annotations

from pathlib import Path

from learch_torch.tasks.common.data_maker import data_maker_parser
from learch_torch.tasks.taxi.data import GeneratedTaxi, TaxiData, generate, write
from learch_torch.tasks.taxi.osm_data import osm_directions, read_osm_folder


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; 0."""
    ap = data_maker_parser(prog, __doc__, train=250, val=100, test=250, unit="trips")
    ap.add_argument("--rows", type=int, default=9, help="intersections per column of the road grid")
    ap.add_argument("--cols", type=int, default=9, help="intersections per row of the road grid")
    ap.add_argument("--from-osm", default=None, help="a task.data.format=osm folder to map-match and convert")
    a = ap.parse_args(argv)
    if a.from_osm is not None:
        if (Path(a.out) / "network.json").exists():
            ap.error(f"{Path(a.out) / 'network.json'} exists; give another --out (nothing is overwritten)")
        try:
            osm, trips = read_osm_folder(a.from_osm)
        except (ValueError, OSError) as err:
            ap.error(str(err))
        data = TaxiData(osm.network, trips, directions=osm_directions(osm))
    else:
        data = generate(GeneratedTaxi(a.seed, a.rows, a.cols, a.train, a.val, a.test))
    root = write(data, Path(a.out))
    print(
        f"wrote {root}: {data.network.num_nodes} intersections, {data.network.num_edges} segments, "
        + ", ".join(f"{s} {len(t)} trips" for s, t in data.trips.items())
    )
    return 0
