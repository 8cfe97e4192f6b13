"""Reproduction (e): exponentiated against additive LEARCH on navigation, and every learner side by side on the
same held-out maps: cost ratio, path match, training time, model size, inference time.

The study is ``learch_torch.experiments.learners_navigation`` (its data and learner settings are described
there; ``--help`` lists the options).

    python scripts/repro_learners_navigation.py [--quick] [--out DIR]
"""

import matplotlib

# Agg and pyplot before the study's imports, as the script always had them: the import order moves float32 sums
matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401

from learch_torch.experiments.learners_navigation import main  # noqa: E402

if __name__ == "__main__":
    main()
