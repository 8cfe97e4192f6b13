"""Reproduction (c), thesis 4.1.4 (Fig. 4.2, Algorithms 7 and 8): projected Euclidean functional gradient descent
against functional gradient descent in an RKHS, for kernel logistic regression.

The study is ``learch_torch.experiments.kernel_vs_euclidean`` (its data, objective and outputs are described
there; ``--help`` lists the options).

    python scripts/repro_kernel_vs_euclidean.py [--quick] [--out DIR]
"""

import matplotlib

# Agg and pyplot before the study's imports, as the script always had them: the import order moves float32 sums
matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401

from learch_torch.experiments.kernel_vs_euclidean import main  # noqa: E402

if __name__ == "__main__":
    main()
