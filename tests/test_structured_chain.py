"""Chain MMSC: Viterbi, loss-augmented Viterbi and the best wrong labelling against brute-force enumeration of
every labelling; each risk's subgradient against central finite differences; the structured hinge is >= 0 and
0 at a separating w."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from learch_torch.core.step_sizes import StepSize
from learch_torch.structured import (
    RISKS,
    ChainFitSettings,
    ChainModel,
    best_other,
    chain_fit_steps,
    chain_metrics,
    loss_augmented_viterbi,
    pad_chains,
    risk_and_subgradient,
    viterbi,
)
from learch_torch.structured.risks import objective
from learch_torch.structured.viterbi import chain_score


def random_batch(seed: int, n: int = 6, k: int = 3, d: int = 4, max_len: int = 4):
    rng = np.random.default_rng(seed)
    lens = rng.integers(1, max_len + 1, size=n)
    lens[0] = max_len
    xs = [rng.normal(size=(m, d)) for m in lens]
    ys = [rng.integers(0, k, size=m) for m in lens]
    return pad_chains(xs, ys, dtype=torch.float64), rng


def brute(unary, trans, length, y=None, exclude_truth=False):
    """(best labelling, best score) over all K^length labellings of one chain, by enumeration."""
    k = unary.shape[1]
    best, arg = -np.inf, None
    for lab in itertools.product(range(k), repeat=length):
        if exclude_truth and list(lab) == list(y[:length]):
            continue
        s = sum(unary[j, lab[j]] for j in range(length)) + sum(
            trans[lab[j], lab[j + 1]] for j in range(length - 1)
        )
        if y is not None and not exclude_truth:
            s += sum(lab[j] != y[j] for j in range(length))
        if s > best + 1e-12:
            best, arg = s, lab
    return arg, best


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("k", [2, 3])
def test_viterbi_and_its_loss_augmented_and_best_wrong_forms_match_brute_force(seed, k):
    batch, rng = random_batch(seed, k=k)
    unary = torch.as_tensor(rng.normal(size=(len(batch), batch.mask.shape[1], k)))
    trans = torch.as_tensor(rng.normal(size=(k, k)))
    plain, s_plain = viterbi(unary, trans, batch.mask)
    aug, s_aug = loss_augmented_viterbi(unary, trans, batch.mask, batch.y)
    other, s_other = best_other(unary, trans, batch.mask, batch.y)
    for i, length in enumerate(batch.lengths.tolist()):
        u, t, y = unary[i].numpy(), trans.numpy(), batch.y[i].numpy()
        for got, score, want in (
            (plain, s_plain, brute(u, t, length)),
            (aug, s_aug, brute(u, t, length, y)),
            (other, s_other, brute(u, t, length, y, exclude_truth=True)),
        ):
            assert got[i, :length].tolist() == list(want[0])
            assert (got[i, length:] == -1).all()
            assert score[i].item() == pytest.approx(want[1], abs=1e-9)
    # the scores returned are those of the labellings returned
    assert torch.allclose(chain_score(unary, trans, batch.mask, plain), s_plain)
    assert torch.allclose(chain_score(unary, trans, batch.mask, other), s_other)


def test_best_wrong_labelling_has_no_answer_with_one_label():
    unary, mask = torch.zeros(1, 2, 1), torch.ones(1, 2, dtype=torch.bool)
    _, score = best_other(unary, torch.zeros(1, 1), mask, torch.zeros(1, 2, dtype=torch.int64))
    assert score.item() == float("-inf")


def _model(seed: int, k: int, d: int) -> ChainModel:
    g = torch.Generator().manual_seed(seed)
    return ChainModel(
        torch.randn(k, d, generator=g, dtype=torch.float64),
        torch.randn(k, generator=g, dtype=torch.float64),
        torch.randn(k, k, generator=g, dtype=torch.float64),
    )


@pytest.mark.parametrize("risk", RISKS)
@pytest.mark.parametrize("seed", range(3))
def test_each_risks_subgradient_is_its_gradient_at_a_random_point(risk, seed):
    """At a random w every argmax is unique and no hinge sits at its kink (almost surely), so the risk is
    differentiable there and the subgradient must equal central finite differences."""
    batch, _ = random_batch(10 + seed, n=5)
    model, lam = _model(seed, 3, batch.dim), 0.3
    w = model.flat()
    r, g = risk_and_subgradient(model, batch, risk)
    grad = g.flat() / len(batch) + lam * w
    eps, fd = 1e-6, torch.zeros_like(w)
    for p in range(w.numel()):
        e = torch.zeros_like(w)
        e[p] = eps
        hi = objective(model.with_flat(w + e), batch, risk, lam)
        lo = objective(model.with_flat(w - e), batch, risk, lam)
        fd[p] = (hi - lo) / (2 * eps)
    assert torch.allclose(grad, fd, atol=1e-6), (grad - fd).abs().max()
    assert float(r.mean()) + 0.5 * lam * float(w @ w) == pytest.approx(objective(model, batch, risk, lam))


def test_the_structured_hinge_is_nonnegative_and_zero_at_a_separating_w():
    batch, _ = random_batch(3, n=8, k=3, d=3)
    for seed in range(5):
        r, _ = risk_and_subgradient(_model(seed, 3, batch.dim), batch, "structured")
        assert (r >= -1e-12).all()
    # features that name the label: W = c * onehot separates with margin c - 1 per part >= the Hamming loss
    y = batch.y
    x = torch.nn.functional.one_hot(y.clamp(min=0), 3).to(torch.float64) * batch.mask.unsqueeze(2)
    sep = pad_chains(
        [x[i, :m] for i, m in enumerate(batch.lengths.tolist())],
        [y[i, :m] for i, m in enumerate(batch.lengths.tolist())],
        dtype=torch.float64,
    )
    model = ChainModel(
        2.0 * torch.eye(3, dtype=torch.float64),
        torch.zeros(3, dtype=torch.float64),
        torch.zeros(3, 3, dtype=torch.float64),
    )
    r, g = risk_and_subgradient(model, sep, "structured")
    assert torch.equal(r, torch.zeros_like(r))
    assert torch.allclose(g.flat(), torch.zeros_like(g.flat()), atol=1e-12)  # f(y*) = f(y_i): no step
    assert chain_metrics(model, sep) == {"hamming": 0.0, "word_error": 0.0}
    # at a quarter of that scale the margin (0.5 per part) no longer covers the loss: the risk is positive
    r, _ = risk_and_subgradient(ChainModel(0.25 * model.W, model.b, model.T), sep, "structured")
    assert (r > 0).all()


@pytest.mark.parametrize("method", ["batch", "incremental", "online"])
def test_each_method_lowers_the_objective_and_resumes_exactly(method):
    batch, _ = random_batch(5, n=12, k=3, d=4)
    settings = ChainFitSettings("structured", method, StepSize("sqrt", 0.5), 0.01)
    steps = list(chain_fit_steps(batch, 3, settings, 6, seed=2))
    assert [s.t for s in steps] == list(range(7))
    assert steps[-1].objective < steps[0].objective
    again = list(chain_fit_steps(batch, 3, settings, 6, seed=2, start=steps[3].model, start_iteration=3))
    assert [s.t for s in again] == [4, 5, 6]
    assert torch.equal(again[-1].model.flat(), steps[-1].model.flat())


def test_bad_settings_are_refused_in_one_line():
    with pytest.raises(ValueError, match="risk must be one of"):
        ChainFitSettings(risk="hinge")
    with pytest.raises(ValueError, match="method must be one of"):
        ChainFitSettings(method="newton")
    with pytest.raises(ValueError, match="l2 must be a number >= 0"):
        ChainFitSettings(l2=-1.0)
    with pytest.raises(ValueError, match="chain 1 has features"):
        pad_chains([np.zeros((2, 3)), np.zeros((2, 4))], [[0, 1], [0, 1]])


def test_incremental_passes_refuse_the_inverse_lambda_step():
    from learch_torch.structured.fit import ChainFitSettings

    with pytest.raises(ValueError, match=r"inverse_lambda\) with method=incremental: .* use method=online"):
        ChainFitSettings(method="incremental", step_size=StepSize("inverse_lambda", 1.0))
    assert ChainFitSettings(method="online", step_size=StepSize("inverse_lambda", 1.0)).method == "online"
