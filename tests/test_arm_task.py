"""task=arm (LEARCH through CHOMP) on tiny settings: 6 waypoints, 20 cm voxels, 20 CHOMP iterations.

- a trajectory's visitation (voxel occupancy of its body points) is the gradient of its learned-cost
  functional w.r.t. the voxel costs: ``mu . C`` equals CHOMP's extra term, and autograd's gradient is ``mu``;
- with the hidden preference as its cost, the learner's planner reproduces the expert's demonstrations and the
  MMP term is 0; the loss field is 0 near the demonstrated body path and bounded by loss_scale;
- the folder format round-trips, and wrong joint counts, out-of-limit angles and unknown scenes are one-line
  errors naming the file and entry.
"""

import json

import numpy as np
import pytest
import torch

from learch_torch.chomp.obstacle import obstacle_value
from learch_torch.tasks.arm import ArmTask, CostGrid, VoxelCostField, occupancy
from learch_torch.tasks.arm.features import FEATURE_NAMES

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TINY = {
    "grid": {"lower": [-0.6, -1.0, -0.4], "upper": [1.2, 1.0, 1.4], "voxel": 0.2},
    "chomp": {"waypoints": 6, "iterations": 20, "max_iterations": 40, "restart_every": 20, "voxel": 0.08},
}
GEN = {"num_train": 1, "num_val": 1, "num_test": 1, "problems_per_scene": 2, "seed": 3}


@pytest.fixture(scope="module")
def task():
    return ArmTask(data={"generated": GEN}, **TINY)


def test_occupancy_is_the_gradient_of_the_learned_cost_functional():
    grid = CostGrid(lower=(-0.5, -0.5, -0.2), upper=(0.9, 0.7, 1.0), voxel=0.2)
    gen = torch.Generator().manual_seed(0)
    pts = torch.rand(3, 2, 7, 5, generator=gen, dtype=torch.float64) * 1.6 - 0.6  # some outside the grid
    values = (0.1 + torch.rand(2, grid.size, generator=gen, dtype=torch.float64)).requires_grad_(True)
    field = VoxelCostField(values, grid, weight=1.7)
    c, _ = field(pts, torch.tensor([0, 1]))
    functional = obstacle_value(pts, c)  # CHOMP's discretised arc-length functional, (2,)
    (grad,) = torch.autograd.grad(functional.sum(), values)
    visits = occupancy(pts, grid, weight=1.7)
    for b in range(2):
        assert visits[b].dot(values[b].detach().numpy()) == pytest.approx(
            float(functional[b].detach()), rel=1e-12
        )
        np.testing.assert_allclose(visits[b].dense(grid.size), grad[b].numpy(), atol=1e-12)


def test_examples_and_the_hidden_expert(task):
    train = task.examples("train")
    assert len(train) >= 1 and train.dim == len(FEATURE_NAMES)
    ex = train[0]
    assert ex.num_elements == task.grid.size == 9 * 10 * 9
    hidden = ex.info["context"].hidden
    plan = ex.planner.plan(hidden)
    assert task.path_distance(ex, plan.path) < 1e-4  # the same planner with the expert's cost: its trajectory
    assert ex.demo.dot(hidden) - plan.value == pytest.approx(0.0, abs=1e-3 * abs(plan.value))  # MMP term 0
    assert 0 <= ex.loss.min() and ex.loss.max() <= task.loss_scale
    near = ex.demo.indices[np.argsort(-ex.demo.weights)[:5]]  # the voxels the demonstration occupies most
    assert ex.loss[near].max() < 0.9 * task.loss_scale
    m = task.metrics(
        train, [hidden] * len(train), [ex.planner.plan(hidden)] + [e.planner.plan(hidden) for e in train[1:]]
    )
    assert m["path_distance_cm"] < 0.01 and m["preference_ratio"] == pytest.approx(1.0, abs=1e-4)
    picture = task.render(ex, hidden, plan, plan)
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3


def test_folder_round_trip_and_errors(task, tmp_path):
    root = tmp_path / "data"
    recs = task.records("train")
    task.data_format.write_split(root, "train", recs)
    back = task.data_format.read_split(root, "train")
    assert [r.name for r in back] == [r.name for r in recs]
    np.testing.assert_allclose(back[0].trajectories[0], recs[0].trajectories[0], atol=1e-8)
    tfile = root / "train" / "trajectories.json"
    good = json.loads(tfile.read_text())

    def broken(change):
        doc = json.loads(json.dumps(good))
        change(doc["trajectories"][0])
        tfile.write_text(json.dumps(doc))

    broken(lambda e: e["waypoints"][1].pop())
    with pytest.raises(
        ValueError, match=r"trajectories\[0\]: waypoint 1 has 6 joint values, the arm has 7 joints"
    ):
        task.data_format.read_split(root, "train")
    broken(lambda e: e["waypoints"][2].__setitem__(3, 3.5))
    with pytest.raises(
        ValueError, match=r"trajectories\[0\]: waypoint 2 joint 3 = 3.5000 rad is outside its limits"
    ):
        task.data_format.read_split(root, "train")
    broken(lambda e: e.__setitem__("scene", "kitchen"))
    with pytest.raises(ValueError, match=r"trajectories\[0\]: unknown scene 'kitchen'"):
        task.data_format.read_split(root, "train")


def test_bad_config_and_queries(task):
    with pytest.raises(ValueError, match="task.preference must be one of"):
        ArmTask(preference="sideways")
    with pytest.raises(ValueError, match="task.chomp has unknown keys"):
        ArmTask(chomp={"waypionts": 5})
    with pytest.raises(ValueError, match="query start: unknown configuration 'nowhere'"):
        task.configuration("nowhere", "start")
    with pytest.raises(ValueError, match="query goal: waypoint 0 has 3 joint values"):
        task.configuration([0.0, 0.1, 0.2], "goal")


def test_bad_planner_options_and_learner_defaults():
    with pytest.raises(ValueError, match="task.expert_chomp has unknown keys"):
        ArmTask(expert_chomp={"waypoints": 5})
    with pytest.raises(ValueError, match="method must be one of"):
        ArmTask(chomp={"method": "newton"})
    with pytest.raises(ValueError, match="task.learner_defaults has unknown key 'steps'"):
        ArmTask(learner_defaults={"steps": 3})
    with pytest.raises(ValueError, match=r"task.learner_defaults.novelty must be a number >= 0, got -1"):
        ArmTask(learner_defaults={"novelty": -1})
    with pytest.raises(
        ValueError, match=r"task.chomp.init must be one of \['line', 'rrt', 'auto'\], got 'prm'"
    ):
        ArmTask(chomp={"init": "prm"})
    with pytest.raises(ValueError, match=r"task.expert_chomp.init must be one of .* got 'random'"):
        ArmTask(expert_chomp={"init": "random"})
    with pytest.raises(ValueError, match="task.chomp.rrt_fallback must be true or false, got 'yes'"):
        ArmTask(chomp={"rrt_fallback": "yes"})
    with pytest.raises(ValueError, match="task.chomp.rrt_margin must be a number"):
        ArmTask(chomp={"rrt_margin": None})


def test_a_problem_whose_line_start_stays_in_collision_gets_the_rrt_start(task):
    """rrt_fallback (the task's default): home -> side_low in the household scene stays in collision from the
    straight line within the tiny budget (20 iterations and one perturbed restart: it fails without the
    fallback), and the task's planner plans it once more from an RRT path, solves it and says so (plan, metrics
    and prediction); a problem the line solves is planned bit-identically with and without the fallback, and the
    expert's demonstrations do not use it."""
    from learch_torch.chomp import household_scene
    from learch_torch.tasks.arm import ChompElementPlanner

    assert task.chomp["rrt_fallback"] and task.chomp["init"] == "line"
    off = ArmTask(data={"generated": GEN}, **{**TINY, "chomp": {**TINY["chomp"], "rrt_fallback": False}})
    ones = np.ones(task.grid.size)

    def plan(t: ArmTask, a: str, b: str):
        ctx = t.context("household", household_scene(), "test")
        qa, qb = t.configurations[a], t.configurations[b]
        return ChompElementPlanner(ctx, t.grid, qa, qb, 0, t.cost_weight).plan(ones)

    line, fallback = plan(off, "home", "side_low"), plan(task, "home", "side_low")
    assert not line.success and not line.rrt and line.restarts == 1
    assert fallback.success and fallback.rrt and fallback.restarts >= 2
    assert fallback.path[0] == pytest.approx(task.configurations["home"])
    assert fallback.path[-1] == pytest.approx(task.configurations["side_low"])
    assert plan(task, "home", "side_low").path.tolist() == fallback.path.tolist()  # seeded: repeatable
    easy_off, easy = plan(off, "home", "table_near"), plan(task, "home", "table_near")
    assert easy.success and not easy.rrt
    np.testing.assert_array_equal(easy.path, easy_off.path)
    assert easy.value == easy_off.value
    ex = task.examples("train")[0]
    m = task.metrics([ex, ex], [ones] * 2, [fallback, line])
    assert m["rrt_starts"] == 0.5 and m["success"] == 0.5

    class Uniform:
        def costs(self, features: torch.Tensor) -> torch.Tensor:
            return torch.ones(features.shape[0], dtype=torch.float64)

    answer = task.predict(Uniform(), {"start": "home", "goal": "side_low"}).answer
    assert answer["rrt_start"] and answer["success"] and answer["restarts"] >= 2
    # the expert plans without the fallback: the demonstrations are those of the task without it
    for split in ("train", "test"):
        for r1, r2 in zip(task.records(split), off.records(split), strict=True):
            assert len(r1.trajectories) == len(r2.trajectories)
            for q1, q2 in zip(r1.trajectories, r2.trajectories, strict=True):
                np.testing.assert_array_equal(q1, q2)


def test_task_arm_sets_its_learner_and_trainer_defaults_and_the_command_line_wins():
    """conf/learner/exp_learch.yaml and conf/trainer/default.yaml read task.learner_defaults / trainer_defaults,
    with the values they had before for tasks that set none."""
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    conf = str(Path(__file__).resolve().parents[1] / "conf")
    got = {}
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        for ov in (
            [],
            ["task=footstep"],
            ["task=arm"],
            ["task=arm", "learner.novelty=0.5", "trainer.monitor=val/x"],
        ):
            cfg = compose(config_name="train", overrides=ov)
            got[tuple(ov)] = (cfg.learner.novelty, cfg.learner.step_size.alpha0, cfg.trainer.monitor)
    assert got[()] == got[("task=footstep",)] == (1.0, 1.0, "val/objective")
    assert got[("task=arm",)] == (0.0, 0.25, "val/path_distance_cm")
    assert got[("task=arm", "learner.novelty=0.5", "trainer.monitor=val/x")] == (0.5, 0.25, "val/x")
    with pytest.raises(ValueError, match="task.trainer_defaults has unknown key 'iterations'"):
        ArmTask(trainer_defaults={"iterations": 3})
    with pytest.raises(ValueError, match="task.trainer_defaults.monitor must be a validation metric"):
        ArmTask(trainer_defaults={"monitor": "train/objective"})


def test_hmc_as_the_task_planner_reproduces_its_seeded_expert():
    """task.chomp.method=hmc: expert and learner draw the same seeded HMC chains, so the hidden cost gives the
    demonstrations back exactly (MMP term 0); with expert_chomp the expert plans by covariant descent instead."""
    hmc = {**TINY, "chomp": {**TINY["chomp"], "method": "hmc", "chains": 2}}
    task = ArmTask(data={"generated": GEN}, **hmc)
    ex = task.examples("train")[0]
    hidden = ex.info["context"].hidden
    plan = ex.planner.plan(hidden)
    assert task.path_distance(ex, plan.path) < 1e-4
    assert ex.demo.dot(hidden) - plan.value == pytest.approx(0.0, abs=1e-3 * abs(plan.value))
    mixed = ArmTask(data={"generated": GEN}, expert_chomp={"method": "covariant", "chains": 1}, **hmc)
    covariant = ArmTask(data={"generated": GEN}, **TINY)
    np.testing.assert_array_equal(  # the expert's demonstrations are covariant descent's
        mixed.records("train")[0].trajectories[0], covariant.records("train")[0].trajectories[0]
    )
