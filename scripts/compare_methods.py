"""Every learner on both navigation benchmarks (classic and aerial worlds) in one table: held-out cost ratio
(mean and worst over data seeds), path match within 2 cells, training time to the best validation, inference
time per map, and a learning curve of exponentiated LEARCH over 1, 3, 10 and 30 training maps.

The study is ``learch_torch.experiments.compare_methods`` (its methods are one list of (name, overrides);
``--help`` lists the options). docs/results/compare_methods.md reports the default run.

    python scripts/compare_methods.py [--scale quick|default|medium|full] [--seeds 101 102 103] [--out DIR]
"""

import matplotlib

matplotlib.use("Agg")

from learch_torch.experiments.compare_methods import main  # noqa: E402

if __name__ == "__main__":
    main()
