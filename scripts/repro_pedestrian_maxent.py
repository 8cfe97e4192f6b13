"""The nonlinear MaxEnt pedestrian model (``learch-train task=pedestrian learner=exp_learch
learner.objective_kind=nll``, the MLP ensemble fitted to the functional gradient of the tracks' NLL) on several
data sets: train, then ``learch-evaluate split=test`` of ``best.pt``; prints the docs/pedestrian.md table.

The study is ``learch_torch.experiments.pedestrian_maxent_table`` (what it reports per data set is described
there; ``--help`` lists the options).

    python scripts/repro_pedestrian_maxent.py --roots data/pedestrian_example DIR1 DIR2 DIR3 --out OUT \\
        [--temperature 2.0 --floor 2.0 --alpha0 1.0 --iterations 15 --novelty 0]
"""

from learch_torch.experiments.pedestrian_maxent_table import main

if __name__ == "__main__":
    main()
