"""Footstep prediction against the baselines a user tries first (nominal foothold, best fixed offset, nearest
neighbour), with paired standard errors per test decision.

The study is ``learch_torch.experiments.footstep_baselines`` (``--help`` lists the options).

    python scripts/repro_footstep_baselines.py            # seeds 0 1 2: docs/results/footstep_baselines.md
    python scripts/repro_footstep_baselines.py --quick    # tiny boards, seconds
"""

from learch_torch.experiments.footstep_baselines import main

if __name__ == "__main__":
    main()
