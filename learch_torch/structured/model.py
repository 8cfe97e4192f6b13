"""The linear chain model of MMSC: per-label part weights, label biases and a label-transition table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from learch_torch.structured.chain import ChainBatch
from learch_torch.structured.viterbi import chain_score, viterbi


@dataclass
class ChainModel:
    """w = (W, b, T) of the score ``s(x, y) = sum_j (W[y_j] . x_j + b[y_j]) + sum_j T[y_j, y_{j+1}]``.

    The parameter vector w of Eq. 7.4 is ``flat()``: W (K, d), b (K,) and T (K, K) concatenated; its joint
    feature map f(x, y) is :func:`~learch_torch.structured.risks.joint_features`.

    Attributes:
        W: (K, d) part weights per label.
        b: (K,) label biases.
        T: (K, K) transition scores (``T[a, c]``: label a followed by c).
    """

    W: torch.Tensor
    b: torch.Tensor
    T: torch.Tensor

    @classmethod
    def zeros(
        cls, labels: int, dim: int, dtype: torch.dtype = torch.float32, device: Any = "cpu"
    ) -> ChainModel:
        """The model w = 0 (every labelling ties), where the subgradient methods start."""
        z = torch.zeros
        return cls(
            z(labels, dim, dtype=dtype, device=device),
            z(labels, dtype=dtype, device=device),
            z(labels, labels, dtype=dtype, device=device),
        )

    @property
    def labels(self) -> int:
        """K, the number of labels."""
        return int(self.W.shape[0])

    @property
    def dim(self) -> int:
        """d, the part feature dimension."""
        return int(self.W.shape[1])

    def unary(self, x: torch.Tensor) -> torch.Tensor:
        """(N, L, K) unary scores W[k] . x_j + b[k] of (N, L, d) part features."""
        return x @ self.W.T + self.b

    def score(self, batch: ChainBatch, labels: torch.Tensor) -> torch.Tensor:
        """(N,) scores s(x_i, labels_i) of (N, L) labellings."""
        return chain_score(self.unary(batch.x), self.T, batch.mask, labels)

    def predict(self, batch: ChainBatch) -> torch.Tensor:
        """(N, L) Viterbi labels argmax_y s(x_i, y) (Eq. 7.1; -1 at padding)."""
        return viterbi(self.unary(batch.x), self.T, batch.mask)[0]

    def flat(self) -> torch.Tensor:
        """w as one vector: [W.ravel(), b, T.ravel()] (K d + K + K^2,)."""
        return torch.cat([self.W.reshape(-1), self.b, self.T.reshape(-1)])

    def with_flat(self, w: torch.Tensor) -> ChainModel:
        """The model of the vector ``w`` laid out as :meth:`flat`."""
        k, d = self.labels, self.dim
        return ChainModel(w[: k * d].reshape(k, d), w[k * d : k * d + k], w[k * d + k :].reshape(k, k))

    def state_dict(self) -> dict[str, Any]:
        """The weights (CPU tensors), for checkpoints."""
        return {"W": self.W.detach().cpu(), "b": self.b.detach().cpu(), "T": self.T.detach().cpu()}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> ChainModel:
        """The model saved by :meth:`state_dict`.

        Raises:
            ValueError: the shapes do not form a chain model.
        """
        W, b, T = (torch.as_tensor(state[key]) for key in ("W", "b", "T"))
        k = W.shape[0] if W.ndim == 2 else -1
        if W.ndim != 2 or b.shape != (k,) or T.shape != (k, k):
            raise ValueError(f"not a chain model: W {tuple(W.shape)}, b {tuple(b.shape)}, T {tuple(T.shape)}")
        return cls(W, b, T)
