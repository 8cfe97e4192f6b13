"""The footstep Task: examples in one block, loss fields, metrics against oracles, pictures, predict, learning."""

import numpy as np
import pytest
import torch

from learch_torch.core.task import Prediction, check_task
from learch_torch.planning.elements import ArgminPlanner
from learch_torch.tasks.footstep import FootstepTask

TINY = {
    "num_train": 1,
    "num_val": 1,
    "num_test": 1,
    "sequences_per_board": 1,
    "length": 1.4,
    "width": 0.8,
    "max_steps": 16,
}


@pytest.fixture(scope="module")
def task():
    return FootstepTask(data={"generated": TINY}, loss_scale=1.0)


class Oracle:
    """A 'model' whose costs are the demonstration's one-hot (cost 1 there, 2 elsewhere) for a fixed block."""

    def __init__(self, examples):
        self.examples = examples

    def costs(self, features):
        out = torch.full((features.shape[0],), 2.0, dtype=torch.float64)
        for i, ex in enumerate(self.examples):
            out[961 * i + int(ex.demo.indices[0])] = 1.0
        return out


def test_it_is_a_task_and_a_split_is_one_block_of_961_candidates_per_decision(task):
    check_task(task)
    assert set(task.query_keys) == {"heights", "cell_size", "stance", "heading", "foot", "steps"}
    ex = task.examples("train")
    n = len(ex)
    assert n == 16 and len(ex.blocks) == 1 and ex.blocks[0].shape == (n * 961, len(task.feature_names))
    assert np.array_equal(ex.offsets, 961 * np.arange(n)) and isinstance(ex[0].planner, ArgminPlanner)
    for e in ex:
        k = int(e.demo.indices[0])
        assert (
            np.linalg.norm(e.info["candidates"][k] - e.info["chosen"]) < 1e-9
        )  # generated choices are candidates
        assert e.loss[k] == 0.0


def test_loss_fields_squared_and_bounded(task):
    ex = task.examples("train")[3]
    v = ex.info["candidates"]
    d2 = ((v - v[int(ex.demo.indices[0])]) ** 2).sum(1)
    np.testing.assert_allclose(ex.loss, 0.5 * d2 / 0.02**2, rtol=1e-9)
    bounded = FootstepTask(data={"generated": TINY}, loss="bounded", loss_scale=1.0).examples("train")[3]
    np.testing.assert_allclose(bounded.loss, 1 - np.exp(-0.5 * d2 / 0.02**2), rtol=1e-9)
    assert bounded.loss.max() <= 1.0
    with pytest.raises(ValueError, match="task.loss must be one of"):
        FootstepTask(loss="hinge")


def test_metrics_of_the_demonstration_are_perfect_and_of_the_nominal_brute_force(task):
    ex = task.examples("val")
    costs = [np.ones(961) for _ in ex]
    demo = [ArgminPlanner(961).plan(np.where(np.arange(961) == e.demo.indices[0], 0.5, 1.0)) for e in ex]
    m = task.metrics(ex, costs, demo)
    assert m["foothold_error_cm"] == pytest.approx(0.0, abs=1e-7) and m["within_2cm"] == 1.0
    assert m["regret"] == pytest.approx(0.0) and m["cost_ratio"] == pytest.approx(1.0)
    nominal = [ArgminPlanner(961).plan(np.where(np.arange(961) == 480, 0.5, 1.0)) for _ in ex]
    m = task.metrics(ex, costs, nominal)
    err = [np.linalg.norm(e.info["candidates"][480] - e.info["chosen"]) for e in ex]
    reg = [e.info["hidden_costs"][480] - e.info["hidden_costs"][e.demo.indices[0]] for e in ex]
    assert m["foothold_error_cm"] == pytest.approx(100 * np.mean(err))
    assert m["regret"] == pytest.approx(np.mean(reg))  # may be < 0: the expert chose with noise


def test_render_and_predict_with_a_rollout(task, tmp_path):
    ex = task.examples("val")
    img = task.render(ex[0], np.linspace(1, 2, 961), None, ArgminPlanner(961).plan(np.linspace(1, 2, 961)))
    assert (
        img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[1] > img.shape[0]
    )  # two panels, framed
    heights = tmp_path / "h.npy"
    np.save(heights, task.records("val")[0].heights)
    info = ex[0].info
    query = {
        "heights": "h.npy",
        "cell_size": 0.01,
        "stance": info["stance"].tolist(),
        "heading": info["heading"],
        "foot": info["foot"],
        "steps": 4,
    }
    pred = task.predict(Oracle([]), query, base_dir=tmp_path)  # constant costs: the first candidate
    assert isinstance(pred, Prediction) and len(pred.answer["steps"]) == 4
    assert pred.answer["foothold"] == pytest.approx(info["candidates"][0].tolist(), abs=1e-6)
    assert [s["foot"] for s in pred.answer["steps"]] == [
        info["foot"],
        (info["foot"] + 1) % 4,
        (info["foot"] + 2) % 4,
        (info["foot"] + 3) % 4,
    ]
    assert set(pred.pictures) == {"decision", "sequence"} and pred.pictures["sequence"].dtype == np.uint8
    with pytest.raises(ValueError, match=r"query foot must be an index 0-3"):
        task.predict(Oracle([]), {**query, "foot": 7}, base_dir=tmp_path)
    with pytest.raises(
        ValueError, match=r"query cell_size 0.02 differs from the trained task.cell_size 0.01"
    ):
        task.predict(Oracle([]), {**query, "cell_size": 0.02}, base_dir=tmp_path)
    with pytest.raises(FileNotFoundError, match=r"heights .*nope.npy does not exist"):
        task.predict(Oracle([]), {**query, "heights": "nope.npy"}, base_dir=tmp_path)
    with pytest.raises(ValueError, match=r"the query lacks \['stance'\]"):
        task.predict(Oracle([]), {k: v for k, v in query.items() if k != "stance"}, base_dir=tmp_path)


def test_rollouts_of_the_expert_match_the_expert(task):
    from learch_torch.tasks.footstep.expert import expert_chooser
    from learch_torch.tasks.footstep.rollout import rollout

    board = task.boards("test")[0]
    rec = board.record
    s = rec.sequences[0][0]
    chooser = expert_chooser(task.robot, board.emaps, rec.cell_size, rec.expert)
    a = rollout(task.robot, chooser, s.stance[None], np.array([s.heading]), np.array([s.foot]), 6)
    b = rollout(
        task.robot, chooser, np.stack([s.stance] * 2), np.array([s.heading] * 2), np.array([s.foot] * 2), 6
    )
    np.testing.assert_allclose(b.footholds[1], a.footholds[0])  # batched rollouts equal one at a time

    class Centre:  # the nominal foothold as a model: the square's centre is cheapest
        def costs(self, features):
            c = torch.full((features.shape[0] // 961, 961), 2.0, dtype=torch.float64)
            c[:, 480] = 1.0
            return c.reshape(-1)

    m = task.rollouts(Centre(), "test", steps=8, every=4)
    assert m["expert_within_limits"] == 1.0 and 0 <= m["rollout_within_limits"] <= 1
    assert m["rollout_distance_cm"] > 0 and m["rollout_regret"] > -0.5


def test_exponentiated_learch_beats_the_nominal_foothold_on_regret(one_torch_thread):
    from learch_torch.core import ExponentiatedLearch, MLPEnsembleRegressor, Trainer

    data = {**TINY, "num_train": 2, "sequences_per_board": 2, "max_steps": 40, "length": 1.8, "seed": 3}
    task = FootstepTask(data={"generated": data}, loss_scale=0.3)
    learner = ExponentiatedLearch(
        regressor=MLPEnsembleRegressor(members=2, hidden=15, steps=60, max_samples=2048), novelty=0.0
    )
    res = Trainer(iterations=5, checkpoint_dir="", progress=False, train_metrics=False).fit(
        learner, task.examples("train"), task.examples("val"), hooks=task
    )
    val = task.examples("val")
    nominal = task.metrics(
        val,
        [np.ones(961)] * len(val),
        [ArgminPlanner(961).plan(np.where(np.arange(961) == 480, 0, 1.0) + 1) for _ in val],
    )
    assert res.history[-1]["val/regret"] < nominal["regret"]
    assert res.history[-1]["val/foothold_error_cm"] < res.history[0]["val/foothold_error_cm"]


def test_baseline_nominal_chooses_the_nominal_foothold_computed_independently(task):
    """The nominal foothold by hand: the swing foot's body-frame home spot (LittleDog: x +-0.101 m, y +-0.074 m)
    moved 5/8 of a stride forward, placed from the stance's centroid along its heading."""
    home = {0: (-0.101, 0.074), 1: (0.101, 0.074), 2: (-0.101, -0.074), 3: (0.101, -0.074)}
    examples = task.examples("test")
    rule = task.baselines(task.examples("train"), examples)
    assert (
        set(rule) == {"nominal", "fixed_offset", "nearest_neighbour"}
        and len(rule["nominal"]) == len(examples) > 0
    )
    for ex, costs in zip(examples, rule["nominal"], strict=True):
        info = ex.info
        x, y = home[int(info["foot"])]
        x += 0.625 * task.robot.stride
        c, s = np.cos(info["heading"]), np.sin(info["heading"])
        want = np.asarray(info["stance"]).mean(0) + np.array([c * x - s * y, s * x + c * y])
        chosen = info["candidates"][int(ArgminPlanner(len(costs)).plan(costs).path[0])]
        assert np.linalg.norm(chosen - want) < 1e-9  # metres
        assert costs.shape == (961,) and np.sum(costs == costs.min()) == 1
