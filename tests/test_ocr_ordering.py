"""Fig. 7.1's ordering, as a test that can fail: on small generated word sets the structured margin's test
Hamming error after 10 incremental passes is below the perceptron's (thesis 7.4.1: step 1 / (2 sqrt(t)),
lambda = 1 / (200 N)).

Setting: 300 generated words per data seed, training on folds 0-2 (90 words), testing on folds 3-9 (210 words).
Measured before writing this test on seeds 1-6: structured minus perceptron = -0.008, -0.010, -0.029, -0.010,
-0.010, -0.005 (every seed below). Asserted on seeds 1-3: the mean difference is below -0.005 and no seed's is
above +0.005.
"""

from __future__ import annotations

import numpy as np
import pytest

from learch_torch.structured import ChainFitSettings, chain_fit_steps, chain_metrics
from learch_torch.tasks.ocr.letters import GeneratedOcr, generate
from learch_torch.tasks.ocr.study import as_chains

pytestmark = pytest.mark.slow


def _test_hamming(seed: int, risk: str, train, test) -> float:
    *_, last = chain_fit_steps(train, 26, ChainFitSettings(risk), 10, seed=seed)
    return chain_metrics(last.model, test)["hamming"]


def test_structured_margin_is_below_the_perceptron_in_test_error(one_torch_thread):
    diffs = []
    for seed in (1, 2, 3):
        words = generate(GeneratedOcr(seed=seed, words=300))
        train, test = as_chains(words.select([0, 1, 2])), as_chains(words.select(range(3, 10)))
        structured, perceptron = (_test_hamming(seed, r, train, test) for r in ("structured", "perceptron"))
        diffs.append(structured - perceptron)
    assert float(np.mean(diffs)) < -0.005, diffs
    assert max(diffs) < 0.005, diffs
