"""Grasp prediction against the baselines a user tries first (the best fixed cell, nearest neighbour, a direct
regressor from features to the preshape), with paired standard errors per held-out example.

The study is ``learch_torch.experiments.grasp_baselines`` (``--help`` lists the options).

    python scripts/repro_grasp_baselines.py            # seeds 0 1 2: docs/results/grasp_baselines.md
    python scripts/repro_grasp_baselines.py --quick    # 3 tiny objects, seconds
    python scripts/repro_grasp_baselines.py --curve 6 12 24 48 --out outputs/repro_grasp_curve   # learning curve
"""

from learch_torch.experiments.grasp_baselines import main

if __name__ == "__main__":
    main()
