"""Reproduction (b), thesis Fig. 6.8 (6.6.1): MmpBoost against linear MMP on navigation with the base features
of the thesis: the grayscale image, 5 Gaussian blurs of it (sigma 1, 3, 5, 7, 9) and a constant.

The study is ``learch_torch.experiments.mmpboost`` (the learners, the per-iteration measures and the feature
sets are described there; ``--help`` lists the options).

    python scripts/repro_mmpboost.py [--quick] [--seeds 3] [--expert road|stealthy] [--out DIR]
"""

import matplotlib

# Agg and pyplot before the study's imports, as the script always had them: the import order moves float32 sums
matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401

from learch_torch.experiments.mmpboost import main  # noqa: E402

if __name__ == "__main__":
    main()
