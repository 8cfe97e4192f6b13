"""Train the linear Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) pedestrian models by Algorithm 15 and compare them
(thesis Fig. 9.3): validation NLL per step over the iterations, then next-step accuracy and the coverage of
the true future by the 90% mass of the predicted occupancy on the test split.

The study is ``learch_torch.experiments.iohc_training`` (its data, models and outputs are described there;
``--help`` lists the options).

    python scripts/train_iohc.py [--root DIR] [--models gibbs iohc] [--iterations 60] [--step 2.0] --out OUT
"""

import sys

from learch_torch.experiments.iohc_training import main

if __name__ == "__main__":
    sys.exit(main())
