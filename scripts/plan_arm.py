"""Plan one arm motion with CHOMP (thesis chapter 10) and write what came of it.

    python scripts/plan_arm.py start=table_near goal=shelf_high
    python scripts/plan_arm.py start=[0,0,0,0,0,0,0] goal=cupboard_low arm.planner.config.method=hmc
    python scripts/plan_arm.py start=table_near goal=shelf_high scene=my_scene.yaml init=rrt

The planner is ``conf/arm/wam.yaml`` (config group ``arm``); what goes into the run directory is described in
``learch_torch.experiments.plan_arm``. Bad input ends with a one-line ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from learch_torch.experiments.plan_arm import plan


@hydra.main(version_base="1.3", config_path="../conf", config_name="plan_arm")
def main(cfg: DictConfig) -> None:
    try:
        plan(cfg)
    except ValueError as err:  # bad input: one line, no traceback
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
