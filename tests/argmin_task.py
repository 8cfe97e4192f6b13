"""A task of a few lines, to show (and test) that the Task protocol is all the applications need.

Each example is one decision: pick the cheapest of K candidates whose features are random; the true cost of a
candidate is ``exp(w_true . x)`` and the demonstration is its argmin. Queries are ``{"features": [[...], ...]}``
and answers ``{"choice": k}``.
"""

from __future__ import annotations

import numpy as np
import torch

from learch_torch.core import ExampleSet, Prediction
from learch_torch.core.example import Example
from learch_torch.planning import ArgminPlanner, Visitation


class NoFormat:
    def read_split(self, root, split):
        raise ValueError("the argmin task has no user data format; it generates its data")

    def write_split(self, root, split, records):
        raise ValueError("the argmin task has no user data format")


class ArgminTask:
    name, headline_metrics, query_keys, data_format = "argmin", ("accuracy",), ("features",), NoFormat()

    def __init__(self, candidates: int = 12, dim: int = 4, seed: int = 0, n: dict | None = None) -> None:
        self.k, self.d, self.seed, self.n = candidates, dim, seed, n or {"train": 40, "val": 10, "test": 10}
        self.w_true = np.random.default_rng(seed).normal(size=dim)

    def examples(self, split: str) -> ExampleSet:
        rng = np.random.default_rng([self.seed, ("train", "val", "test").index(split)])
        x = rng.normal(size=(self.n[split] * self.k, self.d)).astype(np.float32)
        best = (x @ self.w_true).reshape(-1, self.k).argmin(1)
        block = torch.from_numpy(x)

        def make(i: int, features: torch.Tensor) -> Example:
            loss = np.ones(self.k)
            loss[best[i]] = 0.0
            demo = Visitation(np.array([best[i]]), np.ones(1))
            return Example(features, demo, loss, ArgminPlanner(self.k), f"{split}{i}", {"best": int(best[i])})

        n = self.n[split]
        return ExampleSet.from_blocks([block], [0] * n, np.arange(n) * self.k, make, [self.k] * n)

    def metrics(self, examples, costs, plans):
        return {
            "accuracy": float(
                np.mean([p.path[0] == ex.info["best"] for ex, p in zip(examples, plans, strict=True)])
            )
        }

    def render(self, example, costs, aug_plan, plan):
        bar = np.zeros((8, self.k, 3), np.uint8)
        bar[:, :, 0] = (255 * costs / costs.max()).astype(np.uint8)
        bar[:, example.info["best"], 1] = 255
        return bar

    def predict(self, model, query, base_dir=None):
        x = torch.as_tensor(np.asarray(query["features"], dtype=np.float32))
        return Prediction({"choice": int(model.costs(x).argmin())})


class StatefulArgminTask(ArgminTask):
    """The argmin task with state fitted at training time (the mean feature of the training split), which
    prediction needs: saved in checkpoints as ``task_state``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.fitted: list[float] | None = None

    def examples(self, split: str) -> ExampleSet:
        out = super().examples(split)
        if split == "train":
            self.fitted = out.blocks[0].mean(0).tolist()
        return out

    def state_dict(self) -> dict:
        return {"fitted": self.fitted}

    def load_state_dict(self, state: dict) -> None:
        self.fitted = state["fitted"]
