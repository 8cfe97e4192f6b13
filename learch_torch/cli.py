"""Console entry points (``learch-train``, ``learch-predict``, ``learch-evaluate``; ``scripts/distill.py``):
Hydra wrappers around ``learch_torch.apps``. User errors are printed as one line and exit with status 2, never a
traceback."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException


def _config_dir() -> str:
    """The repository's ``conf/`` in a source checkout, else the copy installed inside the package."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):
        if (candidate / "train.yaml").is_file():
            return str(candidate)
    raise RuntimeError("learch_torch's Hydra configs (conf/) are missing from this installation")


CONFIG_DIR = _config_dir()


def _guard(fn, cfg: DictConfig):
    from hydra.errors import InstantiationException

    from learch_torch.io.checkpoint import CheckpointError
    from learch_torch.planning.errors import NoPathError

    try:
        return fn(cfg)
    except (
        ValueError,
        TypeError,
        FileNotFoundError,
        CheckpointError,
        NoPathError,
        InstantiationException,
        OmegaConfBaseException,
    ) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train")
def _train(cfg: DictConfig) -> None:
    from learch_torch.apps.train import train

    run_dir = HydraConfig.get().runtime.output_dir
    summary = _guard(lambda c: train(c, run_dir), cfg)
    fin = summary["final"]
    print(json.dumps({k: v for k, v in fin.items() if not k.startswith("time/")}, indent=None))
    print(
        f"run directory: {run_dir}\n  checkpoints: {run_dir}/checkpoints/{{last,best}}.pt\n"
        f"  TensorBoard: tensorboard --logdir {run_dir}/tb"
    )


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="predict")
def _predict(cfg: DictConfig) -> None:
    from learch_torch.apps.predict import predict

    target = _guard(predict, cfg)
    print(f"wrote {target}")


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="evaluate")
def _evaluate(cfg: DictConfig) -> None:
    from learch_torch.apps.evaluate import evaluate

    print(json.dumps(_guard(evaluate, cfg)))


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="distill")
def _distill(cfg: DictConfig) -> None:
    from learch_torch.apps.distill import distill

    print(json.dumps(_guard(distill, cfg)))


def train_main() -> None:
    _train()


def predict_main() -> None:
    _predict()


def evaluate_main() -> None:
    _evaluate()


def distill_main() -> None:
    _distill()
