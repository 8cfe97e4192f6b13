"""Held-out cost ratio of the shipped learners over several generated data seeds.

The study is ``learch_torch.experiments.rare_terrain`` (what it records and how to choose settings on seeds
disjoint from the reported ones is described there; ``--help`` lists the options).

    python scripts/sweep_rare_terrain.py --seeds 10 11 12 13 14 --learners exp_learch loglinear --out R.json
    python scripts/sweep_rare_terrain.py --seeds 1 2 3 --learners exp_learch --set learner.novelty=0 --out A.json
"""

from learch_torch.experiments.rare_terrain import main

if __name__ == "__main__":
    main()
