"""Thin wrapper of the installed ``learch-train-iohc`` (learch_torch/experiments/iohc_training.py): train the
linear Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) pedestrian models by Algorithm 15 and compare them (Fig. 9.3)."""

import sys

from learch_torch.experiments.iohc_training import main

if __name__ == "__main__":
    sys.exit(main())
