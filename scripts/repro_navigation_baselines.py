"""Navigation against the baselines a user tries first (the straight line from start to goal, uniform
costs), with paired standard errors per held-out demonstration.

The study is ``learch_torch.experiments.navigation_baselines`` (``--help`` lists the options).

    python scripts/repro_navigation_baselines.py            # seeds 10 11 12: docs/results/navigation_baselines.md
    python scripts/repro_navigation_baselines.py --quick    # 2 small maps, 2 iterations
"""

from learch_torch.experiments.navigation_baselines import main

if __name__ == "__main__":
    main()
