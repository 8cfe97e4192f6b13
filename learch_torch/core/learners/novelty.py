"""Caution where the demonstrations show nothing alike: a novelty prior on the score (docs/learners.md).

MMP only separates terrain as far as the training demonstrations need (thesis 5.6): terrain the experts never
cross and the loss-augmented plans rarely reach keeps costs near the initial ones, and held-out plans cut
through it. Field robots whose costs were learned by LEARCH met the same problem with online novelty detection
(terrain unlike anything seen in training is treated as expensive until shown otherwise). Here the
novelty of a feature vector is its distance to the demonstrated elements' features
(:class:`~learch_torch.core.regressors.NoveltyDistance`: k-means centres of the standardised demonstrated rows,
0 within the 90% quantile of their own distances, rising linearly beyond), and ``novelty * novelty(x)`` is added
to every score as a fixed prior (:meth:`CostFunction.set_prior`): under the exp link a cost multiplier of up to
``exp(novelty * cap)``, under the additive link a cost offset.

By default (``novelty_in_training=false``) the training plans do not see the prior: the learner fits the
demonstrations exactly as without it, and the prior acts where the model is validated, checkpointed and used
(validation, ``best.pt``, ``learch-predict``), as a novelty detector does on a deployed robot. With
``novelty_in_training=true`` the training plans see it too and the steps correct it wherever a loss-augmented plan
shows it wrong; on the selection seeds that undid much of the caution (docs/learners.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import ExampleSet
from learch_torch.core.regressors import fit_novelty


@dataclass
class NoveltySettings:
    """The novelty prior as learner config keys (``learner.novelty`` etc.).

    Args:
        novelty: weight of the prior on the score (0 disables it).
        novelty_clusters: k-means centres of the demonstrated features.
        novelty_quantile: distances up to this quantile of the demonstrated rows' own count as familiar.
        novelty_cap: largest novelty (so the largest score offset is ``novelty * novelty_cap``).
        novelty_in_training: whether the training plans see the prior (default: only validation and use do).
    """

    novelty: float = 0.0
    novelty_clusters: int = 32
    novelty_quantile: float = 0.9
    novelty_cap: float = 4.0
    novelty_in_training: bool = False

    @property
    def train_with_prior(self) -> bool:
        """Whether the trainer's training scores include the prior."""
        return bool(self.novelty_in_training)

    def _check_novelty(self) -> None:
        if not (isinstance(self.novelty, (int, float)) and self.novelty >= 0):
            raise ValueError(f"learner.novelty must be >= 0, got {self.novelty!r}")
        if not isinstance(self.novelty_clusters, int) or self.novelty_clusters < 1:
            raise ValueError(
                f"learner.novelty_clusters must be a positive integer, got {self.novelty_clusters!r}"
            )
        if not 0.0 < self.novelty_quantile < 1.0:
            raise ValueError(f"learner.novelty_quantile must be in (0, 1), got {self.novelty_quantile!r}")
        if not self.novelty_cap > 0:
            raise ValueError(f"learner.novelty_cap must be > 0, got {self.novelty_cap!r}")

    def setup(self, model: CostFunction, train: ExampleSet, generator: torch.Generator) -> None:
        """Fit the prior to the demonstrated elements of ``train`` and set it on ``model`` (the trainer calls
        this once, on a fresh model; a resumed model has it in its checkpoint). No-op when ``novelty = 0``."""
        self.setup_sharded(model, lambda: demo_rows(train), generator)

    def setup_sharded(
        self, model: CostFunction, demo_rows: Callable[[], torch.Tensor], generator: torch.Generator
    ) -> None:
        """:meth:`setup` with the demonstrated rows gathered from the shards (``demo_rows()``, fetched only when
        the prior is on)."""
        if self.novelty == 0:
            return
        self.fit_prior(model, demo_rows(), generator)

    def fit_prior(self, model: CostFunction, rows: torch.Tensor, generator: torch.Generator) -> None:
        """Fit the prior to (n, d) raw demonstrated feature rows (:func:`demo_rows`, in example order) and set
        it on ``model``; the Ray backend gathers the rows from its workers."""
        own = torch.Generator(device=generator.device)
        own.set_state(generator.get_state())  # a copy: training draws the same numbers as without the prior
        fn = fit_novelty(
            model.standardizer(rows.float()),
            own,
            clusters=self.novelty_clusters,
            quantile=self.novelty_quantile,
            cap=self.novelty_cap,
        )
        model.set_prior(fn, float(self.novelty))


def demo_rows(examples: ExampleSet) -> torch.Tensor:
    """(n, d) raw features of every demonstrated element of ``examples``, in example order."""
    if not len(examples):
        return torch.zeros(0, examples.dim)
    return torch.cat(
        [ex.features[torch.as_tensor(ex.demo.indices, device=ex.features.device)] for ex in examples]
    )
