"""Thin entry point: see learch_torch.cli (Hydra config: conf/train.yaml)."""

from learch_torch.cli import train_main

if __name__ == "__main__":
    train_main()
