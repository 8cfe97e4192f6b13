"""Reproduction (d), thesis 4.3.4 and Table 4.1: the L2 functional bundle method against projected Euclidean
functional gradient descent with fixed steps (0.005 to 0.1, log-spaced), on binary digit pairs.

The study is ``learch_torch.experiments.bundle_vs_fgd`` (its data, objective, approximators and methods are
described there; ``--help`` lists the options).

    python scripts/repro_bundle_vs_fgd.py [--quick] [--out DIR]
"""

import matplotlib

# Agg and pyplot before the study's imports, as the script always had them: the import order moves float32 sums
matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401

from learch_torch.experiments.bundle_vs_fgd import main  # noqa: E402

if __name__ == "__main__":
    main()
