"""Held-out cost ratio of the shipped learners over several generated data seeds (docs/learners.md, "Rare terrain").

Every learner is built from its Hydra config (``conf/learner/NAME.yaml`` with ``conf/regressor/*.yaml``, plus
``--set key=value`` overrides), trained in-process on the default benchmark of ``conf/task/navigation.yaml``
(or smaller worlds with ``--train/--test/--size``) for ``--iterations``, and the model a user gets
(``best.pt``: the lowest validation objective) is evaluated on ``--split``. The last iterate is evaluated too,
so the gap between model selection and the end of training shows.

Per run it records the per-path cost ratios (so worst paths and their distribution show, not only the mean)
and, for the road expert, the learned cost of every terrain class relative to road (rare, expensive terrain is
where the learners fail). Selection seeds and reported seeds must be disjoint: use 1-5 for choosing settings
(``--split val`` or ``test`` of those seeds) and 10-14 for the figures in docs/learners.md.

    python scripts/sweep_rare_terrain.py --seeds 10 11 12 13 14 --learners exp_learch loglinear --out R.json
    python scripts/sweep_rare_terrain.py --seeds 1 2 3 --learners exp_learch --set learner.novelty=0 --out A.json

Choosing a setting on validation maps of seeds disjoint from the reported ones (the defaults of
docs/learners.md were chosen on seeds 5-6, with 16 validation maps; training and test maps of a seed do not depend on ``num_val``):

    python scripts/sweep_rare_terrain.py --seeds 5 6 --learners bundle --val 16 --split val --set learner.l2=1 --out B.json
    python scripts/sweep_rare_terrain.py --seeds 5 6 --learners exp_learch --val 16 --split val \
        --set task.loss_scale=0.05 --out L.json

``--curve`` records every iteration's held-out ratio (for comparing selection rules afterwards, never for choosing)
and ``--out R.json --report MORE.json ...`` prints the held-out ratio of the iteration each rule picks.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf

from learch_torch.core import CostFunction, Trainer
from learch_torch.core.evaluation import evaluate, example_costs, plan_examples
from learch_torch.experiments.common import CONF_DIR, configured_learner
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.experts import expert_costs
from learch_torch.tasks.navigation.metrics import cost_ratio, path_match
from learch_torch.tasks.navigation.world import CLASS_NAMES

REGRESSOR = {"mmpboost": "tree"}  # the documented pairing (README); others take the default MLP ensemble
ROAD_COSTS = {float(expert_costs(np.full((1, 1), k, np.uint8), "road")[0, 0]): k for k in range(5)}


def build(name: str, regressor: str | None, sets: list[str]) -> Any:
    return configured_learner(name, sets=sets, regressor_name=regressor)


def class_costs(examples: Any, costs: list[np.ndarray]) -> dict[str, float]:
    """Median learned cost of each terrain class over the examples' maps, relative to road's (road expert)."""
    per: dict[int, list[np.ndarray]] = {k: [] for k in range(5)}
    seen = set()
    for ex, c in zip(examples, costs, strict=True):
        if ex.name.split("/")[0] in seen or ex.info.get("hidden_costs") is None:
            continue
        seen.add(ex.name.split("/")[0])
        hid = ex.info["hidden_costs"].ravel()
        for value, k in ROAD_COSTS.items():
            per[k].append(c[hid == value])
    med = {k: float(np.median(np.concatenate(v))) for k, v in per.items() if v and sum(map(len, v))}
    road = med.get(1, 1.0)
    return {CLASS_NAMES[k]: m / road for k, m in med.items()}


def held_out(task: NavigationTask, model: CostFunction, examples: Any, objective: Any) -> dict[str, Any]:
    costs = example_costs(examples, model.score, model.costs_from_score)
    m, _, plans = evaluate(examples, costs, objective, task)
    ratios = [
        cost_ratio(ex.info["hidden_costs"], p.path, ex.info["path"])
        for ex, p in zip(examples, plans, strict=True)
    ]
    matches = [
        path_match(p.path, ex.info["path"], ex.info["shape"], task.match_radius)
        for ex, p in zip(examples, plans, strict=True)
    ]
    return {
        "cost_ratio": float(np.mean(ratios)),
        "path_match": float(np.mean(matches)),
        "objective": m["objective"],
        "ratios": [float(r) for r in ratios],
        "class_costs": class_costs(examples, costs),
    }


def task_settings(tcfg: Any, sets: list[str]) -> dict[str, Any]:
    """The task's loss and feature settings, with ``task.loss_scale=`` / ``task.loss_radius=`` overrides."""
    out = {
        "loss_scale": float(tcfg.loss_scale),
        "loss_radius": float(tcfg.loss_radius),
        "sigmas": list(tcfg.sigmas),
    }
    for s in sets:
        key, value = s.split("=", 1)
        if key.startswith("task."):
            if key[5:] not in ("loss_scale", "loss_radius"):
                raise SystemExit(f"error: --set {key}: only task.loss_scale and task.loss_radius can be set")
            out[key[5:]] = float(value)
    return out


def plan_loss(examples: Any, costs: list[np.ndarray], threads: int | None = None) -> float:
    """Mean over examples of the loss field along the plan under ``costs`` (not loss-augmented), per cell of the
    demonstration: ``l_i . mu(c) / B_i``. Zero when every plan stays on its demonstration; unlike the objective it
    does not change when all costs are scaled (the held-out loss of thesis Fig. 6.8)."""
    plans = plan_examples(examples, costs, threads)
    return float(
        np.mean([p.visitation.dot(ex.loss) / ex.demo.total for ex, p in zip(examples, plans, strict=True)])
    )


class Watcher:
    """Keeps ``model``, the cost function the learner's ``update`` was last given (the current iterate), by
    wrapping that ``update``; the base of the per-iteration hooks below."""

    def __init__(self, learner: Any) -> None:
        self.model: CostFunction | None = None
        update = learner.update

        def capture(model: CostFunction, data: Any) -> Any:
            self.model = model
            return update(model, data)

        learner.update = capture


class Curve(Watcher):
    """Per iteration, the current model's held-out cost ratio and path match on the reported split and its plan loss
    on the validation split (for comparing selection rules afterwards; never used to select)."""

    def __init__(self, learner: Any, task: NavigationTask, val: Any, test: Any) -> None:
        self.task, self.val, self.test, self.rows = task, val, test, []
        super().__init__(learner)

    def __call__(self, t: int, row: dict[str, float]) -> None:
        m = self.model
        assert m is not None
        test_costs = example_costs(self.test, m.score, m.costs_from_score)
        plans = plan_examples(self.test, test_costs)
        ratios = [
            cost_ratio(ex.info["hidden_costs"], p.path, ex.info["path"])
            for ex, p in zip(self.test, plans, strict=True)
        ]
        match = [
            path_match(p.path, ex.info["path"], ex.info["shape"], self.task.match_radius)
            for ex, p in zip(self.test, plans, strict=True)
        ]
        val_costs = example_costs(self.val, m.score, m.costs_from_score)
        self.rows.append(
            {
                "iteration": t,
                "cost_ratio": float(np.mean(ratios)),
                "path_match": float(np.mean(match)),
                "val_plan_loss": plan_loss(self.val, val_costs),
            }
        )


def parser() -> argparse.ArgumentParser:
    """The command line of ``scripts/sweep_rare_terrain.py``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    p.add_argument("--learners", nargs="+", default=["exp_learch"])
    p.add_argument(
        "--set",
        action="append",
        default=[],
        help="learner.KEY=VALUE, regressor.KEY=VALUE, task.loss_scale=VALUE or task.loss_radius=VALUE",
    )
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--split", default="test", choices=("val", "test"))
    p.add_argument("--train", type=int, default=None, help="training maps (default: the task config's)")
    p.add_argument("--val", type=int, default=None)
    p.add_argument("--test", type=int, default=None)
    p.add_argument("--size", type=int, default=None)
    p.add_argument("--expert", default=None)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument(
        "--paired",
        action="store_true",
        help="with learner.novelty > 0 (not in training): also select and evaluate the same run without the prior",
    )
    p.add_argument(
        "--curve",
        action="store_true",
        help="also record every iteration's held-out ratio on --split and plan loss on val (selection rules)",
    )
    p.add_argument("--patience", type=int, default=None, help="trainer.patience (early stopping)")
    p.add_argument("--save-models", default=None, help="folder for each run's best model (NAME_SEED.pt)")
    p.add_argument("--out", required=True, help="results JSON (runs already in it are skipped)")
    p.add_argument(
        "--report",
        nargs="*",
        default=None,
        help="print the selection-rule table of --curve runs in these result files (with --out's) and exit",
    )
    return p


def run(a: argparse.Namespace) -> None:
    """Train and evaluate every learner of ``a.learners`` on every seed of ``a.seeds`` (runs already in ``a.out``
    are skipped; ``a.out`` is rewritten after each run), then print the summary; with ``a.report`` only print
    the selection-rule table of the result files."""
    if a.report is not None:
        merged: dict[str, Any] = {}
        for f in [*a.report, a.out]:
            if Path(f).exists():
                merged.update(
                    {k: v for k, v in json.loads(Path(f).read_text()).items() if not k.startswith("_")}
                )
        summary(merged)
        selection_report(merged)
        return
    torch.set_num_threads(a.torch_threads)
    tcfg = OmegaConf.load(CONF_DIR / "task" / "navigation.yaml")
    gen = dict(OmegaConf.to_container(tcfg.data.generated))
    for key, value in (
        ("num_train", a.train),
        ("num_val", a.val),
        ("num_test", a.test),
        ("size", a.size),
        ("expert", a.expert),
    ):
        if value is not None:
            gen[key] = value
    out_path = Path(a.out)
    results: dict[str, Any] = json.loads(out_path.read_text()) if out_path.exists() else {}
    tset = task_settings(tcfg, a.set)
    results.setdefault(
        "_settings",
        {"generated": gen, "set": a.set, "iterations": a.iterations, "task": tset, "patience": a.patience},
    )
    for seed in a.seeds:
        task = NavigationTask(data={"generated": {**gen, "seed": seed}}, **tset)
        train, val, test = task.examples("train"), task.examples("val"), task.examples(a.split)
        if a.split == "val":
            test = val
        for name in a.learners:
            key = f"{name}/{seed}"
            if key in results:
                continue
            learner = build(name, REGRESSOR.get(name), a.set)
            plain = Plain(learner, val) if a.paired else None
            curve = Curve(learner, task, val, test) if a.curve else None

            def hook(t: int, row: dict[str, float], plain: Any = plain, curve: Any = curve) -> None:
                for h in (plain, curve):
                    if h is not None:
                        h(t, row)

            with tempfile.TemporaryDirectory() as tmp:
                t0, c0 = time.perf_counter(), time.process_time()
                res = Trainer(
                    iterations=a.iterations,
                    patience=a.patience,
                    checkpoint_dir=tmp,
                    progress=False,
                    train_metrics=False,
                ).fit(learner, train, val, hooks=task, on_iteration=hook)
                seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
                best_state = load_checkpoint(Path(tmp) / "best.pt")["model"]
                best = CostFunction.from_state_dict(best_state)
            if a.save_models:
                Path(a.save_models).mkdir(parents=True, exist_ok=True)
                torch.save(best_state, Path(a.save_models) / f"{name}_{seed}.pt")
            row = {
                "seconds": seconds,
                "cpu_seconds": cpu,
                "iterations": res.iterations,
                "stopped_early": res.stopped_early,
                "best_iteration": int(res.best.get("iteration", -1)),
                "best": held_out(task, best, test, learner.objective),
                "last": held_out(task, res.model, test, learner.objective),
                "val_objective": [r.get("val/objective") for r in res.history],
                "val_cost_ratio": [r.get("val/cost_ratio") for r in res.history],
                "val_path_match": [r.get("val/path_match") for r in res.history],
            }
            if curve is not None:
                row["curve"] = curve.rows
            if plain is not None:  # the same run, selected and evaluated without the prior
                row["without_prior"] = {
                    "best_iteration": plain.best_t,
                    "best": held_out(task, plain.best_model(), test, learner.objective),
                    "last": held_out(task, plain.strip(res.model), test, learner.objective),
                }
            results[key] = row
            b = row["best"]
            print(
                f"{key}: best it {row['best_iteration']} ratio {b['cost_ratio']:.3f} "
                f"(worst path {max(b['ratios']):.2f}) match {b['path_match']:.3f}; last ratio "
                f"{row['last']['cost_ratio']:.3f}; classes "
                + " ".join(f"{k}={v:.2f}" for k, v in b["class_costs"].items())
                + f"; {seconds:.0f} s ({cpu:.0f} s CPU)",
                flush=True,
            )
            out_path.write_text(json.dumps(results, indent=1))
    summary(results)


class Plain(Watcher):
    """Follows a run whose learner trains without its prior (``novelty_in_training=false``) and selects the
    model it would have given without the prior: the lowest validation objective of the prior-free scores."""

    def __init__(self, learner: Any, val: Any) -> None:
        if not getattr(learner, "novelty", 0) or getattr(learner, "novelty_in_training", True):
            raise SystemExit("--paired needs learner.novelty > 0 and learner.novelty_in_training=false")
        self.val, self.objective = val, learner.objective
        self.best_obj, self.best_t, self.best_state = float("inf"), 0, None
        super().__init__(learner)

    def strip(self, model: CostFunction) -> CostFunction:
        out = CostFunction.from_state_dict(model.state_dict())
        out.prior = None
        return out

    def __call__(self, t: int, row: dict[str, float]) -> None:
        if t == 1:  # the initial (uniform) model is the first candidate, as best.pt's iteration 0
            self._consider(0, CostFunction(self.model.standardizer, self.model.link, self.model.init))
        self._consider(t, self.strip(self.model))

    def _consider(self, t: int, model: CostFunction) -> None:
        costs = example_costs(self.val, model.score, model.costs_from_score)
        obj, _, _ = evaluate(self.val, costs, self.objective)
        if obj["objective"] < self.best_obj:
            self.best_obj, self.best_t, self.best_state = obj["objective"], t, model.state_dict()

    def best_model(self) -> CostFunction:
        return CostFunction.from_state_dict(self.best_state)


def select(row: dict[str, Any], rule: str) -> int:
    """The iteration a selection rule picks from a run's validation history (iteration 0: the initial model).

    Rules: ``objective`` (lowest validation objective: best.pt), ``last``, ``plan_loss`` (lowest validation plan
    loss), ``val_ratio`` (lowest validation cost ratio: needs hidden costs), ``patienceK`` (best.pt of a run
    stopped after K validations without a lower objective)."""
    obj = row["val_objective"]
    if rule == "objective":
        return int(np.argmin(obj))
    if rule == "last":
        return len(obj) - 1
    if rule == "plan_loss":
        return int(np.argmin([c["val_plan_loss"] for c in row["curve"]])) + 1
    if rule == "val_ratio":
        return int(np.argmin(row["val_cost_ratio"]))
    if rule.startswith("patience"):
        k, best, bad = int(rule[8:]), 0, 0
        for t in range(1, len(obj)):
            if obj[t] < obj[best]:
                best, bad = t, 0
            else:
                bad += 1
                if bad >= k:
                    break
        return best
    raise ValueError(rule)


RULES = ("objective", "last", "plan_loss", "val_ratio", "patience3", "patience5")


def selection_report(results: dict[str, Any]) -> None:
    """Held-out cost ratio (mean over seeds, worst seed) of the model each selection rule picks (--curve runs)."""
    names = sorted({k.split("/")[0] for k in results if "curve" in results[k]})
    print("held-out cost ratio of the iteration each rule selects: mean / worst seed (iterations)")
    for name in names:
        rows = {k.split("/")[1]: v for k, v in results.items() if k.split("/")[0] == name and "curve" in v}
        cells = []
        for rule in RULES:
            picks = {s: select(v, rule) for s, v in rows.items()}
            vals = [
                v["curve"][t - 1]["cost_ratio"] if t > 0 else np.nan
                for v, t in zip(rows.values(), picks.values(), strict=True)
            ]
            cells.append(
                f"{rule} {np.mean(vals):.3f} / {np.max(vals):.3f} ({','.join(str(t) for t in picks.values())})"
            )
        print(f"{name:12s} seeds {','.join(rows)}: " + "; ".join(cells))


def summary(results: dict[str, Any]) -> None:
    names = sorted({k.split("/")[0] for k in results if not k.startswith("_")})
    for name in names:
        rows = [v for k, v in results.items() if k.split("/")[0] == name]
        r = [v["best"]["cost_ratio"] for v in rows]
        last = [v["last"]["cost_ratio"] for v in rows]
        m = [v["best"]["path_match"] for v in rows]
        if all("without_prior" in v for v in rows):
            r0 = [v["without_prior"]["best"]["cost_ratio"] for v in rows]
            print(f"{name:12s} without the prior: mean {np.mean(r0):.3f} worst {max(r0):.3f}")
        print(
            f"{name:12s} seeds {len(r)}: ratio mean {np.mean(r):.3f} worst {max(r):.3f} "
            f"({', '.join(f'{x:.3f}' for x in r)}), match {np.mean(m):.3f}; last iterate mean {np.mean(last):.3f}"
        )


def main(argv: list[str] | None = None) -> None:
    """Parse ``argv`` (default: ``sys.argv``) and :func:`run` the sweep."""
    run(parser().parse_args(argv))
