"""Thesis Fig. 8.1 and the MMSR rows of the footstep-heuristic table: regressed MMP vs MMSR vs MMSR + value
features (docs/footstep_heuristic.md).

The study is ``learch_torch.experiments.mmsr`` (the boards, the measures and how the iterate is selected are
described there; ``--help`` lists the options).

    python scripts/repro_mmsr.py --seeds 1 2 3 --out outputs/mmsr     # the reported seeds
"""

import sys

from learch_torch.experiments.mmsr import main

if __name__ == "__main__":
    sys.exit(main())
