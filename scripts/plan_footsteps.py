"""Thin wrapper of the installed ``learch-plan-footsteps`` (learch_torch/tasks/footstep_heuristic/plan_tool.py)."""

import sys

from learch_torch.tasks.footstep_heuristic.plan_tool import main

if __name__ == "__main__":
    sys.exit(main())
