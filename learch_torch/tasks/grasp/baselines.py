"""Grasp baselines a user tries before a learned cost (docs/results/grasp_baselines.md), beside the task's best
fixed cell: the nearest training example's preshape and a direct regressor from features to the preshape.

An example is one object and approach; its M cells are the preshape grid relative to the approach, the same
grid in the same order for every example, so an example's (M, d) cell features (the PCA-projected rays and the
contact features of the configuration each preshape closes to) describe the object as seen from the approach.
Both baselines read that description, standardised per feature column on the training cells and flattened to
``x`` (M d,):

* ``nearest_neighbour``: the demonstrated cell of the training example with the least ``|x - x_train|``
  (Euclidean, by brute force over every training example; the first on a tie).
* ``regressor``: ridge regression (:class:`sklearn.linear_model.RidgeCV`, its penalty of the least
  leave-one-out error among :data:`RIDGE_ALPHAS` on the training examples) from ``x`` to the demonstrated cell's
  preshape encoded as ``z = (cos roll, sin roll, spread / max_spread, standoff fraction)``; the answer is the
  cell whose encoding is nearest the prediction.

Each is given to ``learch-evaluate`` as costs whose argmin is its answer (``1 + |z_cell - z_hat|^2``, or ``1``
on the chosen cell and ``2`` elsewhere), so the task scores it exactly as the learned model.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from learch_torch.core.example import Example
from learch_torch.tasks.grasp.controller import PreshapeGrid

RIDGE_ALPHAS = tuple(10.0 ** np.arange(-2, 7))  # the ridge penalties RidgeCV chooses among (leave-one-out)
NAMES = ("nearest_neighbour", "regressor")


def descriptors(train: Sequence[Example], examples: Sequence[Example]) -> tuple[np.ndarray, np.ndarray]:
    """(n_train, M d) and (n, M d) float64 flattened cell features of ``train`` and ``examples``, each feature
    column standardised by its mean and deviation over every training cell (deviation 0: left at 1)."""
    tr = torch.stack([ex.features.double() for ex in train])  # (n_train, M, d)
    mean = tr.mean(dim=(0, 1))
    std = tr.std(dim=(0, 1))
    std = torch.where(std > 0, std, torch.ones_like(std))
    ex = torch.stack([e.features.double() for e in examples]) if examples else tr[:0]
    flat = lambda t: ((t - mean) / std).reshape(t.shape[0], -1).cpu().numpy()  # noqa: E731
    return flat(tr), flat(ex)


def nearest_training(train_x: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(n,) index of the nearest (n_train, D) training row to every (n, D) row (Euclidean; the first on a tie)."""
    d2 = (x**2).sum(1)[:, None] - 2 * x @ train_x.T + (train_x**2).sum(1)[None]
    return np.argmin(d2, axis=1)


def demo_cells(examples: Sequence[Example]) -> np.ndarray:
    """(n,) the demonstrated cell of every example."""
    return np.array([int(ex.demo.indices[0]) for ex in examples])


def encode(grid: PreshapeGrid, values: np.ndarray) -> np.ndarray:
    """(N, 4) ``(cos roll, sin roll, spread / max_spread, standoff fraction)`` of (N, 3) preshape values."""
    span = max(grid.max_standoff - grid.min_standoff, 1e-12)
    return np.stack(
        [
            np.cos(values[:, 0]),
            np.sin(values[:, 0]),
            values[:, 1] / grid.max_spread,
            (values[:, 2] - grid.min_standoff) / span,
        ],
        axis=1,
    )


def regressor_predictions(
    grid: PreshapeGrid, train_x: np.ndarray, cells: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """(n, 4) predicted preshape encodings (:func:`encode`) of (n, D) rows by ridge regression on the
    (n_train, D) training rows and their demonstrated ``cells``."""
    from sklearn.linear_model import RidgeCV

    z = encode(grid, grid.values()[cells])
    model = RidgeCV(alphas=RIDGE_ALPHAS).fit(train_x, z)
    return np.asarray(model.predict(x), dtype=np.float64).reshape(len(x), -1)


def one_cell_costs(cell: int, num_cells: int) -> np.ndarray:
    """(C,) costs whose argmin is ``cell``: 1 there, 2 elsewhere."""
    c = np.full(num_cells, 2.0)
    c[cell] = 1.0
    return c


def baseline_costs(
    grid: PreshapeGrid, train: Sequence[Example], examples: Sequence[Example]
) -> dict[str, list[np.ndarray]]:
    """Per baseline name (:data:`NAMES`), per example of ``examples`` (C,) costs whose argmin is that rule's
    answer, fitted on ``train`` only."""
    if not examples:
        return {name: [] for name in NAMES}
    train_x, x = descriptors(train, examples)
    cells = demo_cells(train)
    nn = cells[nearest_training(train_x, x)]
    z_hat = regressor_predictions(grid, train_x, cells, x)  # (n, 4)
    z_cells = encode(grid, grid.values())  # (C, 4)
    d2 = ((z_hat[:, None, :] - z_cells[None]) ** 2).sum(-1)  # (n, C)
    return {
        "nearest_neighbour": [one_cell_costs(int(c), grid.size) for c in nn],
        "regressor": [1.0 + row for row in d2],
    }


__all__ = [
    "NAMES",
    "RIDGE_ALPHAS",
    "baseline_costs",
    "demo_cells",
    "descriptors",
    "encode",
    "nearest_training",
    "one_cell_costs",
    "regressor_predictions",
]
