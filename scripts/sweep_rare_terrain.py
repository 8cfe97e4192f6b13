"""Held-out cost ratio of the shipped learners over several generated data seeds (issue 15, item 1).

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
import yaml
from hydra.utils import instantiate
from omegaconf import OmegaConf

from learch_torch.core import CostFunction, Trainer
from learch_torch.core.evaluation import evaluate, example_costs
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.tasks.navigation import NavigationTask
from learch_torch.tasks.navigation.experts import expert_costs
from learch_torch.tasks.navigation.metrics import cost_ratio, path_match
from learch_torch.tasks.navigation.world import CLASS_NAMES

ROOT = Path(__file__).resolve().parents[1]
REGRESSOR = {"mmpboost": "tree"}  # the documented pairing (README); others take the default MLP ensemble
ROAD_COSTS = {float(expert_costs(np.full((1, 1), k, np.uint8), "road")[0, 0]): k for k in range(5)}


def learner_config(name: str, regressor: str | None, sets: list[str]) -> tuple[Any, Any]:
    cfg = OmegaConf.create(
        {
            "learner": OmegaConf.load(ROOT / "conf" / "learner" / f"{name}.yaml"),
            "regressor": OmegaConf.load(ROOT / "conf" / "regressor" / f"{regressor or 'mlp_ensemble'}.yaml"),
            "device": "cpu",
        }
    )
    for s in sets:
        key, value = s.split("=", 1)
        if key.startswith(("learner.", "regressor.")):
            OmegaConf.update(cfg, key, yaml.safe_load(value), force_add=True)
    return cfg.learner, cfg.regressor


def build(name: str, regressor: str | None, sets: list[str]) -> Any:
    lcfg, rcfg = learner_config(name, regressor, sets)
    return instantiate(lcfg, _partial_=True)(regressor=instantiate(rcfg))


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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    p.add_argument("--learners", nargs="+", default=["exp_learch"])
    p.add_argument("--set", action="append", default=[], help="learner.KEY=VALUE or regressor.KEY=VALUE")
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
    p.add_argument("--save-models", default=None, help="folder for each run's best model (NAME_SEED.pt)")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    torch.set_num_threads(a.torch_threads)
    tcfg = OmegaConf.load(ROOT / "conf" / "task" / "navigation.yaml")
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
    results.setdefault("_settings", {"generated": gen, "set": a.set, "iterations": a.iterations})
    for seed in a.seeds:
        task = NavigationTask(
            data={"generated": {**gen, "seed": seed}},
            loss_scale=float(tcfg.loss_scale),
            loss_radius=float(tcfg.loss_radius),
            sigmas=list(tcfg.sigmas),
        )
        train, val, test = task.examples("train"), task.examples("val"), task.examples(a.split)
        if a.split == "val":
            test = val
        for name in a.learners:
            key = f"{name}/{seed}"
            if key in results:
                continue
            learner = build(name, REGRESSOR.get(name), a.set)
            plain = Plain(learner, val) if a.paired else None
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = Trainer(
                    iterations=a.iterations, checkpoint_dir=tmp, progress=False, train_metrics=False
                ).fit(learner, train, val, hooks=task, on_iteration=plain)
                seconds = time.perf_counter() - t0
                best_state = load_checkpoint(Path(tmp) / "best.pt")["model"]
                best = CostFunction.from_state_dict(best_state)
            if a.save_models:
                Path(a.save_models).mkdir(parents=True, exist_ok=True)
                torch.save(best_state, Path(a.save_models) / f"{name}_{seed}.pt")
            row = {
                "seconds": seconds,
                "best_iteration": int(res.best.get("iteration", -1)),
                "best": held_out(task, best, test, learner.objective),
                "last": held_out(task, res.model, test, learner.objective),
                "val_objective": [r.get("val/objective") for r in res.history],
                "val_cost_ratio": [r.get("val/cost_ratio") for r in res.history],
            }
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
                + f"; {seconds:.0f} s",
                flush=True,
            )
            out_path.write_text(json.dumps(results, indent=1))
    summary(results)


class Plain:
    """Follows a run whose learner trains without its prior (``novelty_in_training=false``) and selects the
    model it would have given without the prior: the lowest validation objective of the prior-free scores."""

    def __init__(self, learner: Any, val: Any) -> None:
        if not getattr(learner, "novelty", 0) or getattr(learner, "novelty_in_training", True):
            raise SystemExit("--paired needs learner.novelty > 0 and learner.novelty_in_training=false")
        self.val, self.objective = val, learner.objective
        self.best_obj, self.best_t, self.best_state = float("inf"), 0, None
        self.model: CostFunction | None = None
        update = learner.update

        def capture(model: CostFunction, data: Any) -> Any:
            self.model = model
            return update(model, data)

        learner.update = capture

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


if __name__ == "__main__":
    main()
