"""Reproduction (c), thesis 4.1.4 (Fig. 4.2, Algorithms 7 and 8): projected Euclidean functional gradient descent
against functional gradient descent in an RKHS, for kernel logistic regression.

The study is ``learch_torch.experiments.kernel_vs_euclidean`` (its data, objective and outputs are described
there; ``--help`` lists the options).

    python scripts/repro_kernel_vs_euclidean.py [--quick] [--out DIR]
"""

from learch_torch.experiments.kernel_vs_euclidean import main

if __name__ == "__main__":
    main()
