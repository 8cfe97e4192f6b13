"""A cheap scan of the novelty prior's settings on models already trained (docs/learners.md).

The study is ``learch_torch.experiments.novelty_sweep`` (the models it loads and the settings it scores are
described there; ``--help`` lists the options).

    python scripts/sweep_novelty.py --models /tmp/models --seeds 3 4 5 --out scan.json
"""

from learch_torch.experiments.novelty_sweep import main

if __name__ == "__main__":
    main()
