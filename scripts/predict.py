"""Thin entry point: see learch_torch.cli (Hydra config: conf/predict.yaml)."""

from learch_torch.cli import predict_main

if __name__ == "__main__":
    predict_main()
