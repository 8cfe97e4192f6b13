"""Leave-one-out grasp prediction over 23 examples (thesis 6.5.2, Fig. 6.6), with baselines.

The study is ``learch_torch.experiments.grasp_loo`` (its predictors, features, caching and the seeds settings
are chosen on are described there; ``--help`` lists the options).

    python scripts/repro_grasp_loo.py --seeds 0 1 2 --curve 5 10 20 30 --out outputs/grasp_loo_ferrari_canny_contacts
"""

from learch_torch.experiments.grasp_loo import main

if __name__ == "__main__":
    main()
