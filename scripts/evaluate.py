"""Thin entry point: see learch_torch.cli (Hydra config: conf/evaluate.yaml)."""

from learch_torch.cli import evaluate_main

if __name__ == "__main__":
    evaluate_main()
