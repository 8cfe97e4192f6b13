"""Behavioural cloning (learner=bc): its defining property against an oracle (a world where the demonstrated
move is a known function of the window: the neighbour marked in the next channel), rollouts that reach the goal
there, loops and the step cap counted as failures (not hangs), and the learner through the real command line
(train, resume, evaluate, predict on engineered features, pixels and the aerial world)."""

import json

import numpy as np
import pytest
import torch
from cli_runner import TINY_NAVIGATION, run_tools, train_resume_evaluate_predict

from learch_torch.core import Standardizer, Trainer
from learch_torch.core.cost_function import CostFunction
from learch_torch.core.evaluation import evaluate
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.learners import BehaviouralCloning
from learch_torch.core.policy import MOVES, MovePolicy, MoveSamples, rollout_examples, rollout_grid
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.planning import GridPathPlanner, visitation_from_path

SIDE, CHANNELS = 20, 4
# the 8 symmetries of the square grid, as maps of (row, col)
SYMMETRIES = [
    lambda r, c: (r, c),
    lambda r, c: (c, r),
    lambda r, c: (SIDE - 1 - r, c),
    lambda r, c: (r, SIDE - 1 - c),
    lambda r, c: (SIDE - 1 - r, SIDE - 1 - c),
    lambda r, c: (c, SIDE - 1 - r),
    lambda r, c: (SIDE - 1 - c, r),
    lambda r, c: (SIDE - 1 - c, SIDE - 1 - r),
]


def marked_example(rng: np.random.Generator, name: str) -> Example:
    """A random monotone path (moves down, right or down-right), turned by one of the 8 symmetries; channel
    k mod 4 marks the path's k-th cell. From cell k the next cell is the one neighbour marked in channel
    (k + 1) mod 4 (cells 4 or more steps apart along a monotone path are never neighbours)."""
    cells = [(1, 1)]
    while max(cells[-1]) < SIDE - 2:
        dr, dc = ((1, 0), (0, 1), (1, 1))[rng.integers(3)]
        cells.append((cells[-1][0] + dr, cells[-1][1] + dc))
    sym = SYMMETRIES[rng.integers(8)]
    path = np.array([sym(r, c) for r, c in cells], dtype=np.int64)
    feats = np.zeros((SIDE, SIDE, CHANNELS), np.float32)
    feats[path[:, 0], path[:, 1], np.arange(len(path)) % CHANNELS] = 1.0
    return Example(
        torch.from_numpy(feats.reshape(-1, CHANNELS)),
        visitation_from_path(path, SIDE),
        np.zeros(SIDE * SIDE),
        GridPathPlanner((SIDE, SIDE), tuple(path[0]), tuple(path[-1])),
        name,
        {"path": path},
        (SIDE, SIDE),
    )


def marked_world(n: int, seed: int) -> ExampleSet:
    rng = np.random.default_rng(seed)
    return ExampleSet.of([marked_example(rng, f"m{seed}_{i}") for i in range(n)])


def oracle_moves(examples: ExampleSet) -> tuple[np.ndarray, np.ndarray]:
    """For every demonstrated move: the move the window determines (the neighbour marked in the next channel,
    found by brute force over the 8 neighbours) and the demonstrated one, as (dr, dc) pairs."""
    found, shown = [], []
    for ex in examples:
        path, feats = ex.info["path"], ex.features.numpy().reshape(SIDE, SIDE, CHANNELS)
        for k in range(len(path) - 1):
            r, c = path[k]
            nxt = (k + 1) % CHANNELS
            hits = [
                (dr, dc)
                for dr, dc in MOVES.tolist()
                if 0 <= r + dr < SIDE and 0 <= c + dc < SIDE and feats[r + dr, c + dc, nxt] == 1.0
            ]
            assert len(hits) == 1, (ex.name, k, hits)  # the world is what it claims: one marked neighbour
            found.append(hits[0])
            shown.append(tuple(path[k + 1] - path[k]))
    return np.array(found), np.array(shown)


def test_bc_learns_the_move_the_window_determines_and_its_rollouts_reach_the_goal():
    train, test = marked_world(40, 0), marked_world(10, 1)
    found, shown = oracle_moves(test)
    assert (found == shown).all()  # the oracle's accuracy is 1
    # a rule from the goal alone (the move closest to the goal's direction) is far from it: the window matters
    moves = MOVES.numpy().astype(np.float64)
    unit = moves / np.hypot(*moves.T)[:, None]
    toward = np.array(
        [
            moves[np.argmax(unit @ (p[-1] - p[k]))]
            for ex in test
            for p in [ex.info["path"]]
            for k in range(len(p) - 1)
        ]
    )
    goal_rule = float(np.mean((toward == shown).all(1)))
    assert goal_rule < 0.75
    learner = BehaviouralCloning(window=3, hidden=32, layers=1, lr=0.01, steps=150, batch_size=256)
    res = Trainer(iterations=3, checkpoint_dir="", progress=False, threads=1, torch_threads=1).fit(
        learner, train, test
    )
    last = res.history[-1]
    assert last["val/move_accuracy"] >= 0.97, last  # the oracle: 1
    assert last["val/move_accuracy"] > goal_rule + 0.2
    assert res.history[0]["val/rollout_failures"] >= 0.5  # the untrained policy: always the first move
    rollouts = rollout_examples(res.model, test)
    reached = [r.reached for r in rollouts]
    assert np.mean(reached) >= 0.8 and last["val/rollout_failures"] == pytest.approx(1 - np.mean(reached))
    same = [
        r.reached and np.array_equal(r.path, ex.info["path"]) for r, ex in zip(rollouts, test, strict=True)
    ]
    assert np.mean(same) >= 0.8  # a rollout that follows the marks is the demonstration itself


def looping_model(shape: tuple[int, int], step_cap: float = 4.0) -> CostFunction:
    """A policy that ignores its inputs: right first, then left (a loop at the right edge)."""
    net = MovePolicy(1, window=1, hidden=4, layers=0, step_cap=step_cap)
    with torch.no_grad():
        net.linears[0].weight.zero_()
        net.linears[0].bias.copy_(torch.tensor([0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0]))  # 4: right, 3: left
    model = CostFunction(Standardizer(1))
    model.append(net, 1.0, 0.0)
    return model


def test_a_looping_policy_is_a_counted_failure_not_a_hang():
    h, w = 8, 8
    model = looping_model((h, w))
    r = rollout_grid(model, torch.zeros(h * w, 1), (h, w), (3, 2), (7, 7))
    # right to the edge (3, 7), then left onto (3, 6), a cell already visited: a loop
    assert not r.reached and r.failure == "loop"
    assert r.path.tolist() == [[3, c] for c in range(2, 8)] + [[3, 6]]
    path = np.array([[1, 1], [2, 2], [3, 3], [4, 4], [5, 5]])  # down-right, away from every edge
    ex = Example(
        torch.zeros(h * w, 1),
        visitation_from_path(path, w),
        np.zeros(h * w),
        GridPathPlanner((h, w), (1, 1), (5, 5)),
        "loop",
        {"path": path},
        (h, w),
    )
    examples = ExampleSet.of([ex, ex])
    metrics, aug, plans = evaluate(examples, [np.ones(h * w)] * 2, 0.05, model=model)
    assert metrics["rollout_failures"] == 1.0 and metrics["rollout_loop"] == 1.0 and aug == []
    assert metrics["move_accuracy"] == 0.0  # the demonstration moves down-right; the policy right
    # the objective is the demonstrated moves' negative log-likelihood under the policy's softmax
    bias = model.terms[0].fn.linears[0].bias.detach().double()
    assert metrics["objective"] == pytest.approx(-float(torch.log_softmax(bias, 0)[7]), rel=1e-6)
    assert len(MoveSamples.of(examples)) == 8
    assert [p.path[-1].tolist() for p in plans] == [[1, 6], [1, 6]]  # right to (1, 7), back onto (1, 6)


def test_distillation_refuses_a_policy_in_one_line():
    from learch_torch.core.distill import distill

    with pytest.raises(ValueError, match=r"holds a path policy \(learner=bc\), not a cost function"):
        distill(looping_model((4, 4)), [torch.zeros(16, 1)], [torch.zeros(16, 1)])


def test_the_step_cap_stops_a_rollout_that_never_arrives():
    h, w = 8, 40
    model = looping_model((h, w), step_cap=0.1)  # ceil(0.1 * 48) = 5 moves
    r = rollout_grid(model, torch.zeros(h * w, 1), (h, w), (3, 2), (7, 30), np.full(h * w, 2.0))
    assert not r.reached and r.failure == "step_cap" and len(r.path) == 6
    assert r.value == pytest.approx(2.0 * 5)  # 5 unit steps at cost 2


@pytest.mark.parametrize(
    "revisits, failure, path",
    [("fail", "loop", [[0, 1], [0, 0], [0, 1]]), ("avoid", "dead_end", [[0, 1], [0, 0]])],
)
def test_a_dead_end_when_revisits_are_avoided(revisits, failure, path):
    net = MovePolicy(1, window=1, layers=0, revisits=revisits)
    with torch.no_grad():
        net.linears[0].weight.zero_()
        net.linears[0].bias.copy_(torch.tensor([0.0, 0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0]))  # left, then right
    model = CostFunction(Standardizer(1))
    model.append(net, 1.0, 0.0)
    # a 1 x 3 corridor: left to (0, 0), whose only neighbour (0, 1) is visited
    r = rollout_grid(model, torch.zeros(3, 1), (1, 3), (0, 1), (0, 2))
    assert not r.reached and r.failure == failure and r.path.tolist() == path


@pytest.mark.parametrize(
    "bad, pattern",
    [
        ({"window": 4}, r"learner.window must be an odd integer >= 1"),
        ({"steps": 0}, r"learner.steps must be a positive integer"),
        ({"step_cap": 0}, r"learner.step_cap must be a number > 0"),
        ({"activation": "gelu"}, r"learner.activation must be one of"),
        ({"revisits": "skip"}, r"learner.revisits must be one of \('fail', 'avoid'\)"),
    ],
)
def test_bad_settings_are_one_line(bad, pattern):
    with pytest.raises(ValueError, match=pattern):
        BehaviouralCloning(**bad)


def test_a_diagonal_demonstration_on_a_4_connected_grid_is_one_line():
    """Its demonstrated move has no admissible label: the moves' NLL would be infinite, so it is refused."""
    h = w = 6
    path = np.array([[1, 1], [2, 2], [3, 3]])
    ex = Example(
        torch.zeros(h * w, 1),
        visitation_from_path(path, w),
        np.zeros(h * w),
        GridPathPlanner((h, w), (1, 1), (3, 3), connectivity=4),
        "diag",
        {"path": path},
        (h, w),
    )
    with pytest.raises(ValueError, match=r"example 'diag' steps diagonally on a 4-connected grid"):
        MoveSamples.of(ExampleSet.of([ex]))


def test_ray_refuses_bc_in_one_line():
    from learch_torch.distributed import check_ray_learner

    with pytest.raises(ValueError, match=r"does not know how to shard the learner BehaviouralCloning"):
        check_ray_learner(BehaviouralCloning())


TINY = [
    "learner=bc",
    "learner.steps=5",
    "learner.hidden=8",
    *TINY_NAVIGATION,
]


def test_train_resume_evaluate_predict_through_the_command_line(tmp_path):
    results = train_resume_evaluate_predict(TINY, tmp_path, predict_with="last.pt")
    run, straight = tmp_path / "run", tmp_path / "straight"
    last = run / "checkpoints" / "last.pt"
    resumed, whole = load_checkpoint(last), load_checkpoint(straight / "checkpoints" / "last.pt")
    assert resumed["iteration"] == whole["iteration"] == 3
    keys = ("train/objective", "val/objective", "val/move_accuracy", "val/rollout_failures", "fit/nll_last")
    for a, b in zip(resumed["history"], whole["history"], strict=True):
        assert [a.get(k) for k in keys] == [b.get(k) for k in keys], (a, b)
    assert resumed["learner"]["net"]["kind"] == "MovePolicy" and len(resumed["model"]["terms"]) == 1
    metrics = json.loads(results[3]["stdout"][results[3]["stdout"].index("{") :])
    row = next(r for r in resumed["history"] if r["iteration"] == 3)
    for k in ("objective", "move_accuracy", "rollout_failures"):  # the restored policy: the same numbers
        assert metrics[k] == pytest.approx(row[f"val/{k}"], rel=1e-9), (k, metrics, row)
    assert (
        "baseline_uniform" in metrics and "objective" not in metrics["baseline_uniform"]
    )  # NLL vs MMP units
    answer = json.loads((tmp_path / "pred" / "prediction.json").read_text())
    assert answer["path"][0] == [1, 2] and answer["rollout"] in ("reached", "loop", "step_cap")
    assert (answer["rollout"] == "reached") == (answer["path"][-1] == [37, 35])


def test_pixels_and_the_aerial_world_train_and_evaluate(tmp_path):
    pix, aerial = tmp_path / "pix", tmp_path / "aerial"
    jobs = [
        ("train", [*TINY, "task.features=pixels", "trainer.iterations=1", f"hydra.run.dir={pix}"], tmp_path),
        ("evaluate", [f"checkpoint={pix / 'checkpoints' / 'last.pt'}", "split=test"], tmp_path),
        (
            "train",
            [*TINY, "task.data.generated.world=aerial", "trainer.iterations=1", f"hydra.run.dir={aerial}"],
            tmp_path,
        ),
        ("evaluate", [f"checkpoint={aerial / 'checkpoints' / 'best.pt'}", "split=test"], tmp_path),
    ]
    results = run_tools(jobs, tmp_path / "jobs.json")
    for r in results:
        assert r["rc"] == 0, r["stderr"]
    for r in (results[1], results[3]):
        m = json.loads(r["stdout"][r["stdout"].index("{") :])
        assert 0.0 <= m["rollout_failures"] <= 1.0 and np.isfinite(m["objective"]) and "move_accuracy" in m
    assert load_checkpoint(pix / "checkpoints" / "last.pt")["learner"]["net"]["args"]["in_dim"] == 3
