"""The one interface every learner sees: an :class:`Example`.

An example is a set of M *elements* (grid cells, candidate footholds, grasp cells, body points) with
a feature matrix over them, a planner from positive per-element costs to an optimal visitation, the demonstrated
visitation and a loss field. Everything task-specific lives behind it (thesis 6.1-6.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from learch_torch.planning.elements import ElementPlanner, Visitation


@dataclass(eq=False)
class Example:
    """One demonstration.

    Attributes:
        features: (M, d) float tensor F_i; examples on one world may share the same tensor object, and the
            learners then cache and evaluate it once.
        demo: demonstrated visitation mu_i (sparse over the M elements).
        loss: (M,) float64 loss field l_i >= 0 (0 on the demonstration).
        planner: turns (M,) positive costs into the optimal visitation.
        name: for logs.
        info: task-specific data (map shape, demonstrated path, hidden costs for metrics, ...).
    """

    features: torch.Tensor
    demo: Visitation
    loss: np.ndarray
    planner: ElementPlanner
    name: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.features.ndim != 2:
            raise ValueError(
                f"example {self.name!r}: features must be (M, d), got shape {tuple(self.features.shape)}"
            )
        m = self.features.shape[0]
        if self.planner.num_elements != m:
            raise ValueError(
                f"example {self.name!r}: planner has {self.planner.num_elements} elements, features have {m}"
            )
        self.loss = np.ascontiguousarray(self.loss, dtype=np.float64)
        if self.loss.shape != (m,):
            raise ValueError(f"example {self.name!r}: loss must have shape ({m},), got {self.loss.shape}")
        if not np.all(np.isfinite(self.loss)) or np.any(self.loss < 0):
            raise ValueError(f"example {self.name!r}: loss field must be finite and >= 0")
        if len(self.demo.indices) == 0:
            raise ValueError(f"example {self.name!r}: the demonstration visits no element")
        if self.demo.indices.min() < 0 or self.demo.indices.max() >= m:
            raise ValueError(f"example {self.name!r}: demonstration indices outside [0, {m})")

    @property
    def num_elements(self) -> int:
        return int(self.features.shape[0])
