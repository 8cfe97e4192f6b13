"""Table 9.2 analogue (thesis 9.5.2): taxi turn prediction on generated road networks with simulated drivers.

The study is ``learch_torch.experiments.taxi`` (the models, how their settings are chosen and the outputs are
described there; ``--help`` lists the options).

    python scripts/repro_taxi.py --seeds 0 1 2 --out outputs/taxi
"""

from learch_torch.experiments.taxi import main

if __name__ == "__main__":
    main()
