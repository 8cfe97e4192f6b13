"""Footstep prediction (thesis 6.5.1): every learner on held-out boards, and the exponentiated-vs-additive claim.

The study is ``learch_torch.experiments.footstep`` (its data, learners, measures and how settings are chosen
are described there; ``--help`` lists the options).

    python scripts/repro_footstep.py --sweep --seeds 100 --steps 0.1 0.3 1.0   # choose settings on validation
    python scripts/repro_footstep.py --seeds 0 1 2                              # the reported table (test boards)
"""

from learch_torch.experiments.footstep import main

if __name__ == "__main__":
    main()
