"""``learch-train trainer.resume=true hydra.run.dir=RUN`` continues with the configuration the checkpoint holds
(command-line changes on top), names each conflicting key with both values, and a failed start leaves no run
folder behind (docs/cli.md, "Resuming a run" and "Mistakes")."""

from __future__ import annotations

import os

import pytest
from cli_runner import SMALL, one_error, run_tools
from omegaconf import OmegaConf

from learch_torch.apps.resume import resumed_config
from learch_torch.io.checkpoint import load_checkpoint
from learch_torch.io.output_dirs import before_run, undo_failed_start
from learch_torch.tasks.navigation import GeneratedData, generate_split
from learch_torch.tasks.navigation.folder import write_split


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("resume")
    data = tmp / "data"
    gen = GeneratedData(num_train=2, num_val=1, num_test=0, size=16, paths_per_map=1, seed=3)
    for split in ("train", "val"):
        write_split(data, split, generate_split(gen, split))
    run, fresh, mine = tmp / "run", tmp / "fresh" / "run", tmp / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("the user's")
    empty = tmp / "empty"
    empty.mkdir()  # the user's (empty) folder, named through ".." below: never removed
    resume = ["trainer.resume=true", f"hydra.run.dir={run}"]
    jobs = [
        ("train", ["task.data.root=data", "trainer.iterations=2", *SMALL, f"hydra.run.dir={run}"], tmp),
        ("train", [*resume, "trainer.iterations=4"], tmp.parent),  # no other override, from elsewhere
        ("train", [*resume, "trainer.iterations=6", "regressor.hidden=8", f"task.data.root={tmp}"], tmp),
        ("train", [*resume, "trainer.iterations=6", "device=cuda"], tmp),
        ("train", ["task.sigmas=[-1]", f"hydra.run.dir={fresh}"], tmp),
        ("train", ["task.sigmas=[-1]", f"hydra.run.dir={mine}"], tmp),
        ("train", ["task.sigmas=[-1]", "hydra.run.dir=jobs/../empty"], tmp),
    ]
    keys = ("first", "resumed", "conflict", "device", "fresh", "mine", "empty")
    results = dict(zip(keys, run_tools(jobs, tmp / "jobs.json"), strict=True))
    return results, {"tmp": tmp, "run": run, "data": data, "fresh": fresh, "mine": mine, "empty": empty}


def test_resume_continues_with_the_checkpoints_config(runs):
    results, ctx = runs
    assert results["first"]["rc"] == 0, results["first"]["stderr"]
    r = results["resumed"]
    assert r["rc"] == 0, r["stderr"]
    ck = load_checkpoint(ctx["run"] / "checkpoints" / "last.pt")
    assert ck["iteration"] == 4
    assert [row["iteration"] for row in ck["history"]] == [0, 1, 2, 3, 4]
    cfg = ck["config"]
    assert (cfg["regressor"]["members"], cfg["regressor"]["hidden"], cfg["regressor"]["steps"]) == (1, 2, 5)
    assert cfg["task"]["data"]["root"] == str(ctx["data"].resolve())
    assert cfg["trainer"]["iterations"] == 4 and cfg["logger"]["_target_"].endswith("NullLogger")
    assert "from the command line: trainer.iterations" in r["stderr"]
    assert "after iteration 2" in r["stderr"]


def test_a_conflicting_override_is_named_with_both_values(runs):
    results, ctx = runs
    line = one_error(results["conflict"])
    assert line.startswith("error: trainer.resume: ")
    assert "regressor.hidden is 2 in the checkpoint, 8 on the command line" in line
    assert (
        f"task.data.root is '{ctx['data'].resolve()}' in the checkpoint, '{ctx['tmp'].resolve()}' on the command line"
        in line
    )
    assert line.endswith("drop these overrides or start a new run")
    device = one_error(results["device"])
    assert "task.device is 'cpu' in the checkpoint, 'cuda' on the command line" in device
    # the refused attempts left the run's .hydra as the resumed run wrote it
    overrides = (ctx["run"] / ".hydra" / "overrides.yaml").read_text()
    assert "trainer.iterations=4" in overrides and "regressor.hidden" not in overrides
    assert load_checkpoint(ctx["run"] / "checkpoints" / "last.pt")["iteration"] == 4


def test_a_failed_start_removes_only_the_folder_it_created(runs):
    results, ctx = runs
    one_error(results["fresh"])
    assert not ctx["fresh"].exists() and not ctx["fresh"].parent.exists()
    one_error(results["mine"])
    assert sorted(p.name for p in ctx["mine"].iterdir()) == ["notes.txt"]
    one_error(results["empty"])
    assert ctx["empty"].is_dir() and not any(
        ctx["empty"].iterdir()
    )  # existed before: kept, and left as it was


def test_undo_keeps_what_a_run_wrote_and_other_files(tmp_path):
    run = tmp_path / "a" / "run"
    before = before_run(run)
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("x")
    (run / "config.yaml").write_text("written by the run")
    undo_failed_start(before)
    assert (run / "config.yaml").is_file()  # the run wrote something: kept
    (run / "config.yaml").unlink()
    undo_failed_start(before)
    assert not (tmp_path / "a").exists()
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / ".hydra").mkdir()
    (tmp_path / "keep" / ".hydra" / "overrides.yaml").write_text("old")
    before = before_run(tmp_path / "keep")
    (tmp_path / "keep" / ".hydra" / "overrides.yaml").write_text("new")
    (tmp_path / "keep" / ".hydra" / "hydra.yaml").write_text("new")
    undo_failed_start(before)
    hydra = tmp_path / "keep" / ".hydra"
    assert (hydra / "overrides.yaml").read_text() == "old" and not (hydra / "hydra.yaml").exists()
    before = before_run(tmp_path / "keep")
    (hydra / "overrides.yaml").write_text("resumed")
    last = tmp_path / "keep" / "last.pt"
    last.write_text("a resumed run's iterations")
    os.utime(last, ns=(before.newest + 10**9, before.newest + 10**9))
    undo_failed_start(before)  # the run wrote a checkpoint before it failed: its .hydra stays
    assert (hydra / "overrides.yaml").read_text() == "resumed"


def _cfg(**changes):
    base = {
        "task": {"_target_": "T", "data": {"root": "/d"}, "device": "cpu"},
        "learner": {"_target_": "L", "l2": 0.0},
        "regressor": {"_target_": "R", "hidden": 2},
        "trainer": {
            "_target_": "Tr",
            "iterations": 30,
            "resume": False,
            "checkpoint_dir": "/run/checkpoints",
        },
        "logger": {"_target_": "TB", "log_dir": "/run/tb"},
        "seed": 0,
        "device": "cpu",
    }
    cfg = OmegaConf.create(base)
    for key, value in changes.items():
        OmegaConf.update(cfg, key.replace("__", "."), value, merge=False)
    return cfg


def test_resumed_config_takes_only_what_the_command_line_changes():
    saved = OmegaConf.to_container(_cfg(regressor__hidden=8, trainer__iterations=2))
    saved["trainer"]["checkpoint_dir"] = "/old/checkpoints"
    current = _cfg(trainer__iterations=4, trainer__resume=True, logger={"_target_": "Null"})
    out, named = resumed_config(
        saved, current, _cfg(), ["trainer.iterations=4", "trainer.resume=true", "logger=none"]
    )
    assert out.regressor.hidden == 8 and out.trainer.iterations == 4 and out.trainer.resume is True
    assert out.logger == {"_target_": "Null"}  # a group choice replaces the whole group
    assert named == ["trainer.iterations", "logger"]
    # a task without the default task's keys (task=other): nothing of the default's is added to it
    other = {"_target_": "Other", "size": 3}
    out, _ = resumed_config({**saved, "task": other}, _cfg(task=other), _cfg(), ["task=other"])
    assert OmegaConf.to_container(out.task) == other
    # the checkpoint's group chosen again keeps its values; a key named on its own still comes through
    retyped = _cfg(task=other, task__size=5)
    out, named = resumed_config({**saved, "task": other}, _cfg(task=other), _cfg(), ["task=other"])
    assert named == [] and out.task.size == 3
    with pytest.raises(ValueError, match=r"task\.size is 3 in the checkpoint, 5 on the command line"):
        resumed_config({**saved, "task": other}, retyped, _cfg(), ["task=other", "task.size=5"])
    with pytest.raises(
        ValueError, match=r"^trainer\.resume: seed is 0 in the checkpoint, 1 on the command line"
    ):
        resumed_config(saved, _cfg(seed=1), _cfg(), ["seed=1"])
    # device=cuda changes task.device (an interpolation of device) though the command line does not name it
    with pytest.raises(
        ValueError, match=r"task\.device is 'cpu' in the checkpoint, 'cuda' on the command line"
    ):
        resumed_config(saved, _cfg(device="cuda", task__device="cuda"), _cfg(), ["device=cuda"])
