"""How much any heuristic could gain over Euclidean distance in best-first footstep search, as boards grow.

The study is ``learch_torch.experiments.footstep_best_first_bound`` (what it measures is described there).

    python scripts/footstep_best_first_bound.py --robot quadruped --family walls-large --grow 1 2 --boards 16
"""

from __future__ import annotations

import argparse
import sys

from learch_torch.experiments.footstep_best_first_bound import run
from learch_torch.tasks.footstep_heuristic import BOARD_FAMILIES


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", choices=["biped", "quadruped"], default="quadruped")
    ap.add_argument("--family", default="walls-large", choices=sorted(BOARD_FAMILIES))
    ap.add_argument("--grow", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--boards", type=int, default=16)
    ap.add_argument("--cell", type=float, default=0.025, help="lattice cell (m)")
    ap.add_argument("--headings", type=int, default=32)
    ap.add_argument("--max-states", type=int, default=4_000_000, help="largest lattice built (memory guard)")
    ap.add_argument("--seed", type=int, default=0)
    return run(**vars(ap.parse_args(argv)))


if __name__ == "__main__":
    sys.exit(main())
