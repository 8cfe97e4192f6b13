"""The functional-gradient form of MMSC on chains (learch_torch/structured/functional.py, task.model=functional):
the impulses are the risk's subgradient with respect to the unary scores (autograd through brute-force
enumeration of every labelling as the oracle), the factored evaluation of an MLP ensemble equals its plain
forward on the pair features, one functional step lowers the structured hinge risk on a separable toy, and
task=ocr trains, resumes, evaluates and predicts with it through the applications."""

from __future__ import annotations

import itertools
import json

import pytest
import torch
from helpers import run_script
from test_ocr_cli import _train as ocr_train

from learch_torch.apps.common import load_model
from learch_torch.core.regressors import MLPEnsemble, TreeRegressor
from learch_torch.core.task import FitRun
from learch_torch.structured import pad_chains
from learch_torch.structured.fit import ChainFitSettings
from learch_torch.structured.functional import (
    FunctionalChainModel,
    FunctionalForm,
    chain_impulses,
    functional_fit_steps,
    pair_features,
    unary_gradient,
    values_at_every_label,
)
from learch_torch.tasks.ocr import OcrTask
from learch_torch.tools.make_data import main as make_data


def _enumerated_risk(unary, T, y, risk):
    """r(u) of one chain by enumerating every labelling (differentiable in unary through the max)."""
    length, k = unary.shape
    labellings = list(itertools.product(range(k), repeat=length))
    scores = torch.stack(
        [
            sum(unary[j, lab[j]] for j in range(length))
            + sum(T[lab[j], lab[j + 1]] for j in range(length - 1))
            for lab in labellings
        ]
    )
    hamming = torch.tensor(
        [sum(a != b for a, b in zip(lab, y, strict=True)) for lab in labellings], dtype=unary.dtype
    )
    true = scores[labellings.index(tuple(y))]
    if risk == "structured":
        return ((scores + hamming).max() - true) / length
    if risk == "perceptron":
        return scores.max() - true
    if risk == "unstructured":
        others = scores[hamming > 0]
        return (1.0 + others.max() - true).clamp(min=0.0)
    u_true = unary[torch.arange(length), torch.tensor(y)]
    wrong = unary.masked_fill(torch.nn.functional.one_hot(torch.tensor(y), k).bool(), float("-inf"))
    return (1.0 + wrong.max(1).values - u_true).clamp(min=0.0).sum() / length


@pytest.mark.parametrize("risk", ["structured", "perceptron", "unstructured", "independent"])
def test_the_impulses_are_the_risks_subgradient_in_the_unary_scores(risk):
    gen = torch.Generator().manual_seed(3)
    k, labels = 3, [[0, 2, 1], [1, 1]]  # a chain of 3 positions and a padded one of 2, 3 labels
    chains = pad_chains([torch.randn(len(y), 4, generator=gen) for y in labels], labels, torch.float64)
    for trial in range(5):
        unary = torch.randn(2, 3, k, generator=gen, dtype=torch.float64) * (0.5 + trial)
        T = torch.randn(k, k, generator=gen, dtype=torch.float64)
        r, grad = unary_gradient(unary, T, chains, risk)
        leaf = unary.clone().requires_grad_(True)
        oracle = [_enumerated_risk(leaf[i, : len(y)], T, y, risk) for i, y in enumerate(labels)]
        torch.autograd.backward(sum(oracle))
        assert r.tolist() == pytest.approx([float(o.detach()) for o in oracle], abs=1e-12)
        assert torch.allclose(grad, leaf.grad, atol=1e-12)
        imp = chain_impulses(chains, grad)
        rebuilt = torch.zeros_like(grad)
        rebuilt[imp.example, imp.element // k, imp.element % k] = imp.signed
        assert torch.allclose(rebuilt, -grad)  # the regressor's data set is the negative gradient
        lab = torch.as_tensor(imp.element % k)
        feats = chains.x[torch.as_tensor(imp.example), torch.as_tensor(imp.element // k)]
        assert torch.equal(imp.features, pair_features(feats, lab, k))


def test_the_factored_ensemble_equals_its_forward_on_the_pair_features():
    gen = torch.Generator().manual_seed(0)
    k, d = 5, 7
    fn = MLPEnsemble(d + k, members=3, hidden=4)
    fn.reset(gen)
    x = torch.randn(11, d, generator=gen)
    rows = pair_features(x.repeat_interleave(k, 0), torch.arange(k).repeat(11), k)
    assert torch.allclose(values_at_every_label(fn, x, k), fn(rows).reshape(11, k), atol=1e-6)
    tree, _ = TreeRegressor(max_leaf_nodes=4).fit(_toy_impulses(rows, gen), gen)
    assert torch.equal(values_at_every_label(tree, x, k), tree(rows).reshape(11, k))


def _toy_impulses(rows, gen):
    from learch_torch.core.impulses import ImpulseSet

    n = rows.shape[0]
    return ImpulseSet(
        rows, torch.sign(torch.randn(n, generator=gen)), torch.ones(n), torch.zeros(n), torch.zeros(n)
    )


def _separable_chains(n=24, length=3, k=3, seed=0):
    """Chains whose part features are their label's prototype plus a little noise (separable)."""
    gen = torch.Generator().manual_seed(seed)
    proto = 2.0 * torch.eye(k, 4)
    labels = [torch.randint(0, k, (length,), generator=gen) for _ in range(n)]
    feats = [proto[y] + 0.1 * torch.randn(length, 4, generator=gen) for y in labels]
    return pad_chains(feats, labels)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"link": "linear", "members": 2, "hidden": 5, "steps": 40},
        {"link": "exp", "members": 2, "hidden": 5, "steps": 40},
        {"link": "linear", "regressor": "tree", "leaves": 6},
    ],
)
def test_one_functional_step_lowers_the_structured_risk_on_a_separable_toy(kwargs):
    """Two labels: at f = 0 the all-wrong labelling is the unique loss-augmented maximiser, so the risk is
    differentiable there and a small step along the fitted negative gradient lowers it (4.2.2); with three
    labels f = 0 ties every wrong label and one subgradient need not be a descent direction."""
    chains = _separable_chains(k=2)
    form = FunctionalForm(schedule="constant", alpha0=0.3, **kwargs)
    steps = list(functional_fit_steps(chains, 2, form, ChainFitSettings(), 1, seed=1))
    assert [s.t for s in steps] == [0, 1]
    assert steps[0].objective == pytest.approx(
        1.0
    )  # f = 0: every labelling ties, the risk is the mean Hamming
    assert steps[1].objective < 0.9 * steps[0].objective
    assert steps[1].stats["impulses"] == 2 * 24 * 3 and len(steps[1].model.functions) == 1


def test_functional_steps_separate_a_three_label_toy():
    chains = _separable_chains(k=3)
    form = FunctionalForm(schedule="constant", alpha0=0.5, members=2, hidden=5, steps=40)
    steps = list(functional_fit_steps(chains, 3, form, ChainFitSettings(), 10, seed=1))
    assert steps[-1].objective < 0.25 * steps[0].objective
    assert bool((steps[-1].model.predict(chains) == chains.y).all())


def test_the_model_saves_as_plain_tensors_and_predicts_the_same(tmp_path):
    chains = _separable_chains()
    form = FunctionalForm(members=2, hidden=3, steps=20)
    *_, last = functional_fit_steps(chains, 3, form, ChainFitSettings(), 3, seed=0)
    torch.save(last.model.state_dict(), tmp_path / "m.pt")
    back = FunctionalChainModel.from_state_dict(torch.load(tmp_path / "m.pt", weights_only=True))
    assert torch.equal(back.predict(chains), last.model.predict(chains))
    assert torch.allclose(back.unary(chains.x), last.model.unary(chains.x))


def _train(root, run_dir, *overrides):
    """test_ocr_cli's training run with the functional form (small ensembles)."""
    small = ("task.functional.members=2", "task.functional.hidden=4", "task.functional.steps=20")
    return ocr_train(root, run_dir, "task.model=functional", *small, *overrides)


@pytest.mark.slow
def test_task_ocr_functional_trains_resumes_evaluates_and_predicts(tmp_path):
    data = tmp_path / "ocr"
    assert make_data(["ocr", "--out", str(data), "--words", "60", "--pictures", "1"]) == 0
    root, picture = data / "letter.data", next((data / "words").glob("*.png"))
    run_dir = tmp_path / "run"
    _train(root, run_dir, "trainer.iterations=2")
    _train(root, run_dir, "trainer.iterations=3", "trainer.resume=true")
    ck = {n: torch.load(run_dir / "checkpoints" / f"{n}.pt", weights_only=True) for n in ("best", "last")}
    hist = ck["last"]["history"]
    assert [h["iteration"] for h in hist] == [0, 1, 2, 3] and ck["last"]["model"]["kind"] == "functional"
    assert len(ck["last"]["model"]["functions"]) == 3
    assert ck["best"]["iteration"] == min(hist, key=lambda h: h["val/hamming"])["iteration"]
    task = OcrTask(
        data={"root": str(root)}, model="functional", functional={"members": 2, "hidden": 4, "steps": 20}
    )
    rows = [r.row for r in task.fit_steps(FitRun(3, 0, 1))]  # the resumed run is one uninterrupted fit
    for key in ("val/objective", "train/objective", "val/hamming"):
        assert [h[key] for h in hist] == pytest.approx([r[key] for r in rows], rel=1e-6)
    trained = load_model(str(run_dir / "checkpoints" / "last.pt"))
    metrics = trained.task.evaluate_fitted(trained.model, "test")
    assert metrics["words"] == 48 and 0 <= metrics["hamming"] <= 1
    out = tmp_path / "pred"
    best = run_dir / "checkpoints" / "best.pt"
    run_script("predict.py", f"checkpoint={best}", f"image={picture}", f"out_dir={out}", threads=1)
    answer = json.loads((out / "prediction.json").read_text())
    assert answer["letters"] == len(picture.stem) and len(answer["word"]) == answer["letters"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"model": "kernel"}, r"task.model must be one of \('linear', 'functional'\)"),
        ({"functional": {"link": "log"}}, r"task.functional.link must be one of"),
        ({"functional": {"regressor": "svm"}}, r"task.functional.regressor must be one of"),
        ({"functional": {"alpha0": -1}}, r"task.functional.alpha0 must be > 0"),
        ({"functional": {"members": 0}}, r"task.functional.members"),
        ({"functional": {"depth": 3}}, r"task.functional has unknown keys \['depth'\]"),
    ],
)
def test_bad_functional_settings_are_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        OcrTask(**kwargs)


def test_a_checkpoint_of_the_other_model_is_refused_in_one_line():
    state = FunctionalChainModel(26, 128, torch.zeros(26, 26)).state_dict()
    with pytest.raises(ValueError, match=r"the saved model is functional but task.model=linear"):
        OcrTask().fitted_from_state(state)
    with pytest.raises(ValueError, match=r"the saved model is linear but task.model=functional"):
        OcrTask(model="functional").fitted_from_state({"W": torch.zeros(26, 128)})


@pytest.mark.slow
def test_the_ocr_script_adds_the_functional_row(tmp_path):
    out = tmp_path / "ocr.md"
    args = [
        "--words",
        "100",
        "--seed",
        "4",
        "--iterations",
        "1",
        "--rest-iterations",
        "0",
        "--risks",
        "structured",
    ]
    args += [
        "--folds",
        "0",
        "--functional-iterations",
        "2",
        "--functional-members",
        "1",
        "--functional-steps",
        "5",
    ]
    run_script("repro_ocr.py", *args, "--out", str(out), threads=1)
    text = out.read_text()
    assert "| structured | " in text and "| functional | " in text and "| perceptron | " not in text
    assert "--functional-iterations 2" in text and "mean over the 1 folds" in text
    proc = run_script("repro_ocr.py", "--folds", "12", "--out", str(out), check=False, threads=1)
    assert proc.returncode != 0 and "--folds must be comma-separated folds 0-9" in proc.stderr
