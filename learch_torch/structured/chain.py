"""A padded batch of chain-structured examples (sequence labelling): the data of MMSC on chains."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class ChainBatch:
    """N chains of lengths L_i <= L, padded to L.

    Attributes:
        x: (N, L, d) float part features (zeros at padding).
        y: (N, L) int64 true labels in ``0..K-1`` (-1 at padding).
        mask: (N, L) bool, True at the first L_i positions of chain i (every chain has L_i >= 1).
    """

    x: torch.Tensor
    y: torch.Tensor
    mask: torch.Tensor

    def __post_init__(self) -> None:
        n, length = self.mask.shape
        if self.x.ndim != 3 or self.x.shape[:2] != (n, length) or self.y.shape != (n, length):
            raise ValueError(
                f"ChainBatch: x (N, L, d), y (N, L) and mask (N, L) disagree: {tuple(self.x.shape)}, "
                f"{tuple(self.y.shape)}, {tuple(self.mask.shape)}"
            )
        if n and not bool(self.mask[:, 0].all()):
            raise ValueError("ChainBatch: every chain needs at least one part")

    def __len__(self) -> int:
        return int(self.mask.shape[0])

    @property
    def lengths(self) -> torch.Tensor:
        """(N,) int64 chain lengths L_i (B_i of Eq. 7.4: the number of labels predicted)."""
        return self.mask.sum(1)

    @property
    def dim(self) -> int:
        """d, the feature dimension of a part."""
        return int(self.x.shape[2])

    def take(self, index: torch.Tensor | np.ndarray | Sequence[int]) -> ChainBatch:
        """The chains at ``index`` (a 1-D index), trimmed to their longest length."""
        idx = torch.as_tensor(np.asarray(index, dtype=np.int64), device=self.x.device)
        mask = self.mask[idx]
        width = max(int(mask.sum(1).max()), 1) if len(idx) else 1
        return ChainBatch(self.x[idx, :width], self.y[idx, :width], mask[:, :width])


def pad_chains(
    features: Sequence[np.ndarray | torch.Tensor],
    labels: Sequence[np.ndarray | torch.Tensor | Sequence[int]],
    dtype: torch.dtype = torch.float32,
    device: str | torch.device = "cpu",
) -> ChainBatch:
    """Pad chains of (L_i, d) features and (L_i,) labels into one :class:`ChainBatch`.

    Raises:
        ValueError: counts, lengths or feature dimensions disagree, or a chain is empty.
    """
    if len(features) != len(labels):
        raise ValueError(f"pad_chains: {len(features)} feature blocks but {len(labels)} label sequences")
    feats = [torch.as_tensor(np.asarray(f), dtype=dtype) for f in features]
    labs = [torch.as_tensor(np.asarray(y), dtype=torch.int64) for y in labels]
    if not feats:
        return ChainBatch(
            torch.zeros(0, 1, 0, dtype=dtype),
            torch.zeros(0, 1, dtype=torch.int64),
            torch.ones(0, 1, dtype=torch.bool),
        )
    d = feats[0].shape[1] if feats[0].ndim == 2 else -1
    for i, (f, y) in enumerate(zip(feats, labs, strict=True)):
        if f.ndim != 2 or f.shape[1] != d or y.shape != (f.shape[0],) or f.shape[0] < 1:
            raise ValueError(
                f"pad_chains: chain {i} has features {tuple(f.shape)} and labels {tuple(y.shape)}; expected "
                f"(L, {d}) and (L,) with L >= 1"
            )
    n, length = len(feats), max(f.shape[0] for f in feats)
    x = torch.zeros(n, length, d, dtype=dtype)
    y = torch.full((n, length), -1, dtype=torch.int64)
    mask = torch.zeros(n, length, dtype=torch.bool)
    for i, (f, lab) in enumerate(zip(feats, labs, strict=True)):
        x[i, : len(lab)], y[i, : len(lab)], mask[i, : len(lab)] = f, lab, True
    return ChainBatch(x.to(device), y.to(device), mask.to(device))
