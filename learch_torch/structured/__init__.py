"""Maximum margin structured classification (MMSC, thesis chapter 7) on chains.

A chain example is a sequence of L parts with features ``x`` (L, d) and true labels ``y`` (L,) in ``0..K-1``; the
linear model scores a labelling by ``s(x, y) = sum_j (W[y_j] . x_j + b[y_j]) + sum_j T[y_j, y_{j+1}]``
(:class:`~learch_torch.structured.model.ChainModel`), inference is exact Viterbi over a padded batch of chains
(:mod:`~learch_torch.structured.viterbi`), and the learners are the subgradient methods of 7.1-7.2 (batch,
incremental, online; :mod:`~learch_torch.structured.fit`) on the structured hinge risk of Eq. 7.4 or the two
comparison risks of footnote 8 (:mod:`~learch_torch.structured.risks`). The functional-gradient form
(:mod:`~learch_torch.structured.functional`) learns the unary scores as a function of a (part, label) pair's
features, one regressor fitted to the risk's impulses per iteration (additive or exponentiated).

The representation is factored (per-part features and a K x K transition table), not the dense per-element
feature blocks of :class:`~learch_torch.core.example.ExampleSet`: an OCR chain of 8 letters over 26 labels
would need (8 * 26 + 7 * 26^2) element rows of 128 + 26^2 features each. Training runs through the fit loop as
a task's own fit (:class:`~learch_torch.core.task.SelfFitting`), so checkpoints, resume, selection and logging
are the fit loop's.

Associative Markov networks (7.4.2) are :mod:`~learch_torch.structured.amn` (alpha-expansion inference),
:mod:`~learch_torch.structured.amn_fit` (the subgradient method and the approximate Newton step) and
:mod:`~learch_torch.structured.amn_qp` (the relaxed problem as one QP).
"""

from learch_torch.structured.amn import AMNGraph, AMNModel, alpha_expansion, make_graph
from learch_torch.structured.amn_fit import AMN_METHODS, AMNFitSettings, amn_fit_steps
from learch_torch.structured.chain import ChainBatch, pad_chains
from learch_torch.structured.fit import METHODS, ChainFitSettings, chain_fit_steps, chain_metrics
from learch_torch.structured.functional import FunctionalChainModel, FunctionalForm, functional_fit_steps
from learch_torch.structured.model import ChainModel
from learch_torch.structured.risks import RISKS, risk_and_subgradient
from learch_torch.structured.viterbi import best_other, loss_augmented_viterbi, viterbi

__all__ = [
    "AMN_METHODS",
    "AMNFitSettings",
    "AMNGraph",
    "AMNModel",
    "alpha_expansion",
    "amn_fit_steps",
    "make_graph",
    "METHODS",
    "RISKS",
    "ChainBatch",
    "ChainFitSettings",
    "ChainModel",
    "FunctionalChainModel",
    "FunctionalForm",
    "best_other",
    "chain_fit_steps",
    "chain_metrics",
    "functional_fit_steps",
    "loss_augmented_viterbi",
    "pad_chains",
    "risk_and_subgradient",
    "viterbi",
]
