"""Write a simulated pedestrian data set in the user format (needs jupedsim: the ``pedestrian`` extra).

    learch-make-data pedestrian --out DIR [--train 20 --val 20 --test 20 --seed 0]

DIR/{train,val,test}/office_SEED.png (occupancy, 0 obstacle / 255 free) + office_SEED.json (cell_size, tracks).
``data/pedestrian_example`` was made with the defaults.
"""

from __future__ import annotations

import sys

from learch_torch.tasks.common.data_maker import data_maker_parser
from learch_torch.tasks.pedestrian import GeneratedData, generate_records
from learch_torch.tasks.pedestrian.folder import write_split


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv`` (default: the command line; ``prog`` names the command) and write the set; the exit
    status (2 with one line when jupedsim is missing)."""
    ap = data_maker_parser(prog, __doc__, train=20, val=20, test=20, unit="tracks")
    args = ap.parse_args(argv)
    try:
        recs = generate_records(GeneratedData(args.train, args.val, args.test, args.seed))
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for split, records in recs.items():
        folder = write_split(args.out, split, records)
        n = sum(len(r.tracks) for r in records)
        print(f"{folder}: {n} tracks")
    return 0
