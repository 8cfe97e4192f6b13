"""Thesis 6.6.2 (Figs. 6.9-6.10): a learned 2-D navigation heuristic makes a footstep planner fast.

The study is ``learch_torch.experiments.footstep_heuristic`` (its stages, options and output files are described
there; ``--help`` lists the options).

    python scripts/bench_footstep_heuristic.py                       # 40 train + 8 val + 90 test boards each
    python scripts/bench_footstep_heuristic.py --test 10 --train 10  # a quick look
    python scripts/bench_footstep_heuristic.py --terrain walls-large --fill --cell 0.025 --headings 32 \\
        --grid-cell 0.05 --clearance --select-stages 60,120      # larger boards, finer lattice (Fig. 6.10)
"""

import sys

from learch_torch.experiments.footstep_heuristic import main

if __name__ == "__main__":
    sys.exit(main())
