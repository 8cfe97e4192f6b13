"""Reproduction (a), thesis Fig. 6.1 and 6.2 (6.4.2): log-linear LEARCH against linear MMP on navigation.

The study is ``learch_torch.experiments.loglinear_vs_linear_mmp`` (the features, the claims it checks and how
step sizes are chosen are described there; ``--help`` lists the options).

    python scripts/repro_loglinear_vs_linear_mmp.py [--quick] [--out DIR]
"""

import matplotlib

# Agg and pyplot before the study's imports, as the script always had them: the import order moves float32 sums
matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401

from learch_torch.experiments.loglinear_vs_linear_mmp import main  # noqa: E402

if __name__ == "__main__":
    main()
