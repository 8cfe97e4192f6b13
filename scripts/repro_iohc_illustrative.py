"""The illustrative example of thesis 9.5.1 (Fig. 9.1): 10 stochastic demonstrations on a small open map, 14
random radial-basis features plus a constant, no regularisation. Algorithm 15 optimises the Gibbs model's NLL
directly and, separately, each convex approximation (perceptron 9.6, expert augmentation 9.4.2, soft backup
Algorithm 16); the true NLL is recorded along every run, and the bounds of Eq. 9.9 are checked at every iterate
of every run.

The study is ``learch_torch.experiments.iohc_illustrative`` (the problem, the objectives and the output files
are described there; ``--help`` lists the options).

    python scripts/repro_iohc_illustrative.py [--seeds 0 1 2] [--iterations 100] --out OUT
"""

import sys

from learch_torch.experiments.iohc_illustrative import main

if __name__ == "__main__":
    sys.exit(main())
