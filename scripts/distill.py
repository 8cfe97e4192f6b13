"""Thin entry point: see learch_torch.cli (Hydra config: conf/distill.yaml)."""

from learch_torch.cli import distill_main

if __name__ == "__main__":
    distill_main()
