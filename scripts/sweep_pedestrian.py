"""Choose the pedestrian models' temperature and step sizes on validation tracks of tuning seeds (never the
reported ones), and print the table docs/pedestrian.md quotes.

The study is ``learch_torch.experiments.pedestrian_sweep`` (the sweeps and the seeds they use are described
there; ``--help`` lists the options).

    python scripts/sweep_pedestrian.py --kind linear --roots DIR4 DIR5 --out OUT
    python scripts/sweep_pedestrian.py --kind maxent --roots DIR4 DIR5 --out OUT
"""

from learch_torch.experiments.pedestrian_sweep import main

if __name__ == "__main__":
    main()
