"""LEARCH through CHOMP (task=arm): how much closer the learned planner's trajectories come to held-out
demonstrations than plain CHOMP's (docs/arm.md).

The study is ``learch_torch.experiments.arm_learch`` (the planners compared, the measures and how the settings
were chosen are described there; ``--help`` lists the options).

    python scripts/repro_arm_learch.py --seeds 10 11 12 --out results.json       # one process per seed list
    python scripts/repro_arm_learch.py --collect r10.json r11.json r12.json       # the table
"""

import sys

from learch_torch.experiments.arm_learch import main

if __name__ == "__main__":
    sys.exit(main())
