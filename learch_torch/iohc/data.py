"""Demonstrations on grid maps turned into :class:`~learch_torch.iohc.objectives.StepBatch` objects for the
linear Gibbs / IOHC models: per map its (H, W, d) cost features and free mask, per track its cells and goal."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from learch_torch.iohc.grid import (
    DEFAULT_LAGS,
    STEP_LENGTH,
    action_index,
    momentum_features,
    neighbours,
    optimal_path_features,
    track_histories,
)
from learch_torch.iohc.objectives import StepBatch


@dataclass
class GridDemos:
    """Tracks on grid maps for the linear models.

    Attributes:
        features: per map (H, W, d) float64 cost features (>= 0).
        free: per map (H, W) bool walkable cells.
        tracks: (map index, (K, 2) cells ending at the goal) per track.
        lags: momentum lags of the value features.
    """

    features: Sequence[np.ndarray]
    free: Sequence[np.ndarray]
    tracks: Sequence[tuple[int, np.ndarray]]
    lags: Sequence[int] = DEFAULT_LAGS

    def __post_init__(self) -> None:
        self._value = [
            momentum_features(track_histories(cells, max(self.lags)), self.lags) for _, cells in self.tracks
        ]

    @property
    def num_steps(self) -> int:
        return int(sum(len(c) - 1 for _, c in self.tracks))

    @property
    def dims(self) -> tuple[int, int]:
        """(L value features, d cost features)."""
        return len(self.lags), int(self.features[0].shape[-1])

    def costs(self, m: int, w_c: np.ndarray) -> np.ndarray:
        """(H, W) linear costs ``F w_c`` of map m, ``inf`` on blocked cells."""
        return np.where(self.free[m], self.features[m] @ w_c, np.inf)

    def batch(self, w_c: np.ndarray, value: bool = True) -> StepBatch:
        """The step batch for cost weights ``w_c`` (optimal paths recomputed: one Dijkstra per map and goal)."""
        fields: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        cost_maps: dict[int, np.ndarray] = {}
        parts = []
        for k, (m, cells) in enumerate(self.tracks):
            goal = tuple(int(g) for g in cells[-1])
            if m not in cost_maps:
                cost_maps[m] = self.costs(m, w_c)
            if (m, goal) not in fields:
                fields[(m, goal)] = optimal_path_features(cost_maps[m], self.features[m], goal)
            J, Fs = fields[(m, goal)]
            f = self.features[m].reshape(-1, Fs.shape[-1])
            H, W = J.shape
            s = cells[:-1]
            nbr, inside = neighbours(s, (H, W))
            sflat = s[:, 0] * W + s[:, 1]
            valid = inside & self.free[m].ravel()[nbr] & np.isfinite(J.ravel()[nbr])
            step = (STEP_LENGTH[None, :, None] / 2) * (f[sflat][:, None, :] + f[nbr])  # (N, 8, d)
            phi_c = np.where(valid[..., None], step + Fs.reshape(-1, Fs.shape[-1])[nbr], 0.0)
            chosen = action_index(np.diff(cells, axis=0))
            n = len(s)
            phi_v = self._value[k] if value else np.zeros((n, 8, 0))
            parts.append(
                StepBatch(
                    torch.from_numpy(phi_c),
                    torch.from_numpy(np.ascontiguousarray(phi_v, dtype=np.float64)),
                    torch.from_numpy(valid),
                    torch.from_numpy(chosen),
                    torch.from_numpy(step[np.arange(n), chosen]),
                    torch.zeros(n, dtype=torch.int64),
                )
            )
        return StepBatch.cat(parts)
