"""Thin wrapper of the installed ``learch-plan-arm`` (learch_torch/tools/plan_arm.py; config conf/plan_arm.yaml)."""

from learch_torch.tools.plan_arm import main

if __name__ == "__main__":
    main()
