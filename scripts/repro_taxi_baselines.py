"""Taxi turn prediction against the baselines a user tries first (uniform guess, uniform costs, shortest path,
Markov model of transitions), with paired standard errors per test turn.

The study is ``learch_torch.experiments.taxi_baselines`` (``--help`` lists the options).

    python scripts/repro_taxi_baselines.py            # seeds 0 1 2: docs/results/taxi_baselines.md
    python scripts/repro_taxi_baselines.py --quick    # a 4 x 4 city, seconds
"""

from learch_torch.experiments.taxi_baselines import main

if __name__ == "__main__":
    main()
