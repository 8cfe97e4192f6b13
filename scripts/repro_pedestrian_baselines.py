"""Pedestrian next-step prediction against the baselines a user tries first (uniform guess, shortest path, Markov
model of transitions), with paired standard errors per test step.

The study is ``learch_torch.experiments.pedestrian_baselines`` (``--help`` lists the options).

    python scripts/repro_pedestrian_baselines.py            # seeds 0 1 2: docs/results/pedestrian_baselines.md
    python scripts/repro_pedestrian_baselines.py --quick    # a few simulated tracks, seconds
"""

from learch_torch.experiments.pedestrian_baselines import main

if __name__ == "__main__":
    main()
