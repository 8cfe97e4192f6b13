"""Arm motion (LEARCH through CHOMP) against the planner a user runs without demonstrations (CHOMP with no
workspace cost) and the uniform initial cost, with paired standard errors per test problem.

The study is ``learch_torch.experiments.arm_baselines`` (``--help`` lists the options).

    python scripts/repro_arm_baselines.py            # seeds 10 11 12: docs/results/arm_baselines.md
    python scripts/repro_arm_baselines.py --quick    # 1 scene per split, 2 iterations
    python scripts/repro_arm_baselines.py --curve 1 3 6 --out outputs/repro_arm_curve   # learning curve
"""

from learch_torch.experiments.arm_baselines import main

if __name__ == "__main__":
    main()
