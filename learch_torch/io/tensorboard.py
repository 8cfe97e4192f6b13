"""TensorBoard logging through ``torch.utils.tensorboard``, and a no-op logger for tests and inference."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


class NullLogger:
    """Logs nothing."""

    images_every: int = 0
    num_images: int = 0

    def scalars(self, values: dict[str, float], step: int) -> None:
        pass

    def image(self, tag: str, image: np.ndarray, step: int) -> None:
        pass

    def histogram(self, tag: str, values: np.ndarray, step: int) -> None:
        pass

    def log_config(
        self, config: dict[str, Any], hparams: dict[str, Any], metrics: Sequence[str] = ()
    ) -> None:
        pass

    def close(self) -> None:
        pass


class TensorBoardLogger(NullLogger):
    """Scalars, images (H, W, 3 uint8 RGB) and histograms into ``log_dir`` as TensorBoard event files.

    Args:
        log_dir: folder of the event files (``RUN/tb`` by default).
        images_every: log cost-map pictures every this many iterations (0: never).
        num_images: how many fixed validation examples get a picture.
        histograms: log the impulse-weight histogram.
    """

    def __init__(
        self, log_dir: str = "tb", images_every: int = 5, num_images: int = 2, histograms: bool = True
    ):
        from torch.utils.tensorboard import SummaryWriter

        Path(log_dir).mkdir(parents=True, exist_ok=True)
        self.log_dir = log_dir
        self.images_every = int(images_every)
        self.num_images = int(num_images)
        self.histograms = histograms
        self._writer = SummaryWriter(log_dir=log_dir)

    def scalars(self, values: dict[str, float], step: int) -> None:
        for k, v in values.items():
            if v is not None and np.isfinite(v):
                self._writer.add_scalar(k, float(v), step)
        self._writer.flush()

    def image(self, tag: str, image: np.ndarray, step: int) -> None:
        self._writer.add_image(tag, image, step, dataformats="HWC")

    def histogram(self, tag: str, values: np.ndarray, step: int) -> None:
        if self.histograms and len(values):
            self._writer.add_histogram(tag, np.asarray(values), step)

    def log_config(
        self, config: dict[str, Any], hparams: dict[str, Any], metrics: Sequence[str] = ()
    ) -> None:
        """The resolved run config as text (``config``) and the hyperparameters for TensorBoard's HParams tab,
        with ``metrics`` (scalar tags of this run, e.g. ``val/objective``) as its metric columns."""
        from omegaconf import OmegaConf
        from torch.utils.tensorboard.summary import hparams as hparams_summary

        text = OmegaConf.to_yaml(OmegaConf.create(config))
        self._writer.add_text("config", "```yaml\n" + text + "```", 0)  # markdown code block keeps the layout
        clean = {k: (v if isinstance(v, (bool, int, float, str)) else str(v)) for k, v in hparams.items()}
        for summary in hparams_summary(clean, {m: float("nan") for m in metrics}):
            self._writer.file_writer.add_summary(summary)
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()
