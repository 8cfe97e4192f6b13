"""Generate a taxi turn-prediction data set (road network, simulated drivers' trips) in the task's folder format.

    learch-make-data taxi --out DIR [--seed 0] [--rows 9 --cols 9] [--train 250 --val 100 --test 250]

DIR gets network.json and {train,val,test}.json (see learch_torch/tasks/taxi/data.py); use it with
``learch-train task=taxi task.data.root=DIR``.
"""

from __future__ import annotations

from pathlib import Path

from learch_torch.tasks.common.data_maker import data_maker_parser
from learch_torch.tasks.taxi.data import GeneratedTaxi, generate, write


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; 0."""
    ap = data_maker_parser(prog, __doc__, train=250, val=100, test=250, unit="trips")
    ap.add_argument("--rows", type=int, default=9, help="intersections per column of the road grid")
    ap.add_argument("--cols", type=int, default=9, help="intersections per row of the road grid")
    a = ap.parse_args(argv)
    data = generate(GeneratedTaxi(a.seed, a.rows, a.cols, a.train, a.val, a.test))
    root = write(data, Path(a.out))
    print(
        f"wrote {root}: {data.network.num_nodes} intersections, {data.network.num_edges} segments, "
        + ", ".join(f"{s} {len(t)} trips" for s, t in data.trips.items())
    )
    return 0
